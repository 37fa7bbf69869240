// Internal: pieces shared by the fluid and cell snapshot writers.
#pragma once
#include "hdf5.hpp"
#include "xdmf.hpp"

#include <plexus/io/field.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace plexus::io::detail {

// "<prefix>_<step zero-padded to 8 digits>.h5"
std::string snapshot_name(const std::string& prefix, std::int64_t step);

// Checks name, components and size (`nodes` nodes) of a field; `where` names the caller.
void check_field(const NodeField& field, std::size_t nodes, const std::string& where);

// Writes `field` as dataset `name` under `loc` with shape `node_dims` (+ components if 3) and its
// unit attribute; returns how the index refers to it (file name `file`).
xdmf::NodeAttribute write_node_field(hid_t loc, const std::string& name, const NodeField& field,
                                     std::vector<std::size_t> node_dims, Precision precision,
                                     const std::string& file);

void write_time_attributes(hid_t file, std::int64_t step, double time);

// A snapshot file found in a run directory when a series resumes after a restart.
struct StoredSnapshot {
  std::int64_t step;
  std::string file;  // name relative to the run directory
};
// The files "<prefix>_<step>.h5" in run_dir with step <= last_step, by increasing step.
std::vector<StoredSnapshot> stored_snapshots(const std::filesystem::path& run_dir, const std::string& prefix,
                                             std::int64_t last_step);

// How the index refers to dataset `name` of `loc` (a node field over `node_rank` node indices,
// plus one for vectors), read from the file itself.
xdmf::NodeAttribute stored_node_field(hid_t loc, const std::string& name, std::size_t node_rank,
                                      const std::string& file);

}  // namespace plexus::io::detail

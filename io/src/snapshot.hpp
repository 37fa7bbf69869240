// Internal: pieces shared by the fluid and cell snapshot writers.
#pragma once
#include "hdf5.hpp"
#include "xdmf.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/field.hpp>
#include <plexus/io/fluid_output.hpp>
#include <plexus/io/files.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace plexus::io::detail {

// The index entry (<Grid>) of one fluid snapshot. XDMF lists the slowest index first:
// dimensions, origin and spacing all in z y x order.
std::string fluid_grid_xml(const std::string& file, double time, const UniformGrid& grid,
                           const std::vector<xdmf::NodeAttribute>& fields);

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
// The root attributes of a fluid snapshot: dx, origin (with units) and the node counts (docs/output.md).
void write_grid_attributes(hid_t file, const UniformGrid& grid);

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

// The steps both series writers share. `Snapshots` is a writer's list of {time, grid_xml}.

// Throws unless snapshot (step, time) comes after the last one of the series; `where` names the writer.
template <class Snapshots>
void check_snapshot_order(const std::string& where, std::int64_t step, double time, std::int64_t last_step,
                          const Snapshots& snapshots) {
  if (step <= last_step || (!snapshots.empty() && !(time > snapshots.back().time))) {
    throw Error(where + ": snapshot at step " + std::to_string(step) + ", t = " + xdmf::number(time) +
                    " s does not follow step " + std::to_string(last_step),
                "write snapshots in order of increasing step and time");
  }
}

// Writes snapshot file `path` through "<path>.tmp" and a rename: the time attributes, then
// whatever fill(file) writes; the temporary file is removed if anything throws.
template <class Fill>
void write_snapshot_file(const std::filesystem::path& path, std::int64_t step, double time, Fill&& fill) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  try {
    h5::QuietErrors quiet;
    h5::Handle file = h5::create_file(tmp.string());
    write_time_attributes(file, step, time);
    fill(file);
    file.close("cannot close " + tmp.string());
    commit_file(tmp, path);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

// Appends read(file, stored_snapshot) for each file "<prefix>_<step>.h5" of run_dir with
// step <= restart_step, by increasing step, to `snapshots`; returns the last step, -1 if none.
template <class Snapshots, class Read>
std::int64_t read_stored_series(const std::filesystem::path& run_dir, const std::string& prefix,
                                std::int64_t restart_step, Snapshots& snapshots, Read&& read) {
  std::int64_t last_step = -1;
  h5::QuietErrors quiet;
  for (const StoredSnapshot& s : stored_snapshots(run_dir, prefix, restart_step)) {
    h5::Handle file = h5::open_file_read_only((run_dir / s.file).string());
    snapshots.push_back(read(file, s));
    last_step = s.step;
  }
  return last_step;
}

// Rewrites the index `path`: a temporal collection `name` of the snapshots' grids.
template <class Snapshots>
void write_series_index(const std::filesystem::path& path, const std::string& name, const Snapshots& snapshots) {
  std::string grids;
  for (const auto& s : snapshots) grids += s.grid_xml;
  write_file_atomically(path, xdmf::temporal_collection_document(name, grids));
}

}  // namespace plexus::io::detail

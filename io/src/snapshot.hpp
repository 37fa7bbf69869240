// Internal: pieces shared by the fluid and cell snapshot writers.
#pragma once
#include "hdf5.hpp"
#include "xdmf.hpp"

#include <plexus/io/field.hpp>

#include <cstdint>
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

}  // namespace plexus::io::detail

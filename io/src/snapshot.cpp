#include "snapshot.hpp"

#include <plexus/common/error.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <regex>
#include <type_traits>

namespace plexus::io::detail {

std::string snapshot_name(const std::string& prefix, std::int64_t step) {
  char text[32];
  std::snprintf(text, sizeof text, "_%08lld.h5", static_cast<long long>(step));
  return prefix + text;
}

void check_field(const NodeField& field, std::size_t nodes, const std::string& where) {
  if (field.name.empty() || field.name.find('/') != std::string::npos) {
    throw Error(where + ": field name '" + field.name + "' is not a valid dataset name",
                "name fields with a non-empty word without '/', e.g. \"velocity\"");
  }
  if (field.components != 1 && field.components != 3) {
    throw Error(where + ": field '" + field.name + "' has " + std::to_string(field.components) +
                    " components", "write scalars (1 component) or 3-vectors (3 components)");
  }
  const std::size_t size = std::visit([](auto v) { return v.size(); }, field.values);
  const std::size_t expected = nodes * static_cast<std::size_t>(field.components);
  if (size != expected) {
    throw Error(where + ": field '" + field.name + "' holds " + std::to_string(size) + " values, expected " +
                    std::to_string(expected) + " (" + std::to_string(nodes) + " nodes x " +
                    std::to_string(field.components) + " components)",
                "pass one value per node and component, node-major");
  }
}

xdmf::NodeAttribute write_node_field(hid_t loc, const std::string& name, const NodeField& field,
                                     std::vector<std::size_t> node_dims, Precision precision,
                                     const std::string& file) {
  if (field.components == 3) node_dims.push_back(3);
  const std::vector<hsize_t> dims(node_dims.begin(), node_dims.end());
  xdmf::StoredArray stored{file, "", node_dims, xdmf::NumberType::Float, 8};
  const bool single = precision == Precision::float32;
  h5::Handle set = std::visit(
      [&](auto values) {
        using T = typename decltype(values)::value_type;
        if constexpr (std::is_same_v<T, std::uint8_t>) {
          stored.type = xdmf::NumberType::UChar;
          stored.precision = 1;
          return h5::write_dataset(loc, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, values.data(), dims);
        } else {
          stored.precision = single ? 4 : 8;
          const hid_t memory = std::is_same_v<T, float> ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE;
          return h5::write_dataset(loc, name, single ? H5T_IEEE_F32LE : H5T_IEEE_F64LE, memory,
                                   values.data(), dims);
        }
      },
      field.values);
  h5::write_attribute(set, "unit", field.unit);
  char path[512];
  if (H5Iget_name(set, path, sizeof path) < 0) h5::fail("cannot name dataset " + name, "");
  stored.dataset = path;
  return {field.name, field.components, stored};
}

void write_time_attributes(hid_t file, std::int64_t step, double time) {
  h5::write_attribute(file, "step", step);
  h5::write_attribute(file, "time", time);
  h5::write_attribute(file, "time_unit", std::string("s"));
}

void write_grid_attributes(hid_t file, const UniformGrid& grid) {
  h5::write_attribute(file, "dx", grid.dx);
  h5::write_attribute(file, "dx_unit", std::string("m"));
  h5::write_attribute(file, "origin", std::span<const double>(grid.origin));
  h5::write_attribute(file, "origin_unit", std::string("m"));
  const auto [nx, ny, nz] = grid.nodes;
  const std::array<double, 3> nodes{double(nx), double(ny), double(nz)};
  h5::write_attribute(file, "nodes", std::span<const double>(nodes));
}

std::vector<StoredSnapshot> stored_snapshots(const std::filesystem::path& run_dir, const std::string& prefix,
                                             std::int64_t last_step) {
  const std::regex pattern(prefix + "_([0-9]{8,})\\.h5");
  std::vector<StoredSnapshot> found;
  for (const auto& entry : std::filesystem::directory_iterator(run_dir)) {
    const std::string name = entry.path().filename().string();
    std::smatch match;
    if (!std::regex_match(name, match, pattern)) continue;
    const std::int64_t step = std::stoll(match[1].str());
    if (step <= last_step) found.push_back({step, name});
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.step < b.step; });
  return found;
}

xdmf::NodeAttribute stored_node_field(hid_t loc, const std::string& name, std::size_t node_rank,
                                      const std::string& file) {
  const std::string fix = "remove snapshot files that were not written by plexus from the run directory";
  h5::Handle set = h5::check(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose, "cannot open dataset " + name, fix);
  h5::Handle type = h5::check(H5Dget_type(set), H5Tclose, "cannot read the type of " + name, fix);
  h5::Handle space = h5::check(H5Dget_space(set), H5Sclose, "cannot read the shape of " + name, fix);
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(H5Sget_simple_extent_ndims(space), 0)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  const bool vector = dims.size() == node_rank + 1 && dims.back() == 3;
  if (dims.size() != node_rank && !vector) h5::fail(file + ":" + name + " is not a node field", fix);
  xdmf::StoredArray stored{file, "", {dims.begin(), dims.end()}, xdmf::NumberType::Float,
                           static_cast<int>(H5Tget_size(type))};
  if (H5Tget_class(type) == H5T_INTEGER) stored.type = H5Tget_size(type) == 1 ? xdmf::NumberType::UChar : xdmf::NumberType::Int;
  char path[512];
  if (H5Iget_name(set, path, sizeof path) < 0) h5::fail("cannot name dataset " + name, fix);
  stored.dataset = path;
  return {name, vector ? 3 : 1, stored};
}

}  // namespace plexus::io::detail

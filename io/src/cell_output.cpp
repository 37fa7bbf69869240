#include <plexus/io/cell_output.hpp>

#include "snapshot.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/files.hpp>

#include <set>

namespace plexus::io {

namespace fs = std::filesystem;

namespace {

void check_cell(const CellSurface& c) {
  const std::string where = "cell output, cell " + std::to_string(c.id);
  if (c.positions.size() % 3 != 0 || c.positions.empty()) {
    throw Error(where + ": " + std::to_string(c.positions.size()) + " position values is not N x 3 with N > 0",
                "pass x, y, z for every node");
  }
  if (c.triangles.size() % 3 != 0 || c.triangles.empty()) {
    throw Error(where + ": " + std::to_string(c.triangles.size()) + " triangle indices is not M x 3 with M > 0",
                "pass three node indices per triangle");
  }
  const std::size_t nodes = c.positions.size() / 3;
  for (std::size_t t = 0; t < c.triangles.size(); ++t) {
    if (c.triangles[t] < 0 || static_cast<std::size_t>(c.triangles[t]) >= nodes) {
      throw Error(where + ": triangle " + std::to_string(t / 3) + " refers to node " +
                      std::to_string(c.triangles[t]) + " of " + std::to_string(nodes),
                  "triangle indices must lie in [0, N)");
    }
  }
  std::set<std::string> names{"positions", "triangles"};
  for (const NodeField& f : c.node_fields) {
    detail::check_field(f, nodes, where);
    if (!names.insert(f.name).second) {
      throw Error(where + ": field name '" + f.name + "' is used twice or reserved",
                  "give each node field its own name other than positions and triangles");
    }
  }
}

// One cell as the index refers to it.
struct StoredCell {
  std::string group;  // "cell_<id>"
  std::size_t triangles;
  xdmf::StoredArray triangle_array;
  xdmf::NodeAttribute positions;
  std::vector<xdmf::NodeAttribute> fields;
};

// The index entry of one snapshot: a spatial collection with one Triangle grid per cell.
std::string snapshot_xml(const std::string& file, double time, const std::vector<StoredCell>& cells) {
  std::string xml = "      <Grid Name=\"" + file.substr(0, file.size() - 3) +
                    "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
                    "        <Time Value=\"" + xdmf::number(time) + "\"/>\n";
  for (const StoredCell& c : cells) {
    xml += "        <Grid Name=\"" + c.group + "\" GridType=\"Uniform\">\n"
           "          <Topology TopologyType=\"Triangle\" NumberOfElements=\"" + std::to_string(c.triangles) + "\">\n" +
           xdmf::data_item(c.triangle_array, "            ") +
           "          </Topology>\n"
           "          <Geometry GeometryType=\"XYZ\">\n" +
           xdmf::data_item(c.positions.array, "            ") +
           "          </Geometry>\n" +
           xdmf::attributes(c.fields, "          ") +
           "        </Grid>\n";
  }
  return xml + "      </Grid>\n";
}

// The cells of snapshot file `file` (named `name`), read back to rebuild the index on resume.
std::vector<StoredCell> stored_cells(hid_t file, const std::string& name) {
  std::vector<StoredCell> cells;
  for (const std::string& group_name : h5::link_names(file)) {
    h5::Handle group = h5::check(H5Gopen2(file, group_name.c_str(), H5P_DEFAULT), H5Gclose,
                                 "cannot open group " + group_name + " of " + name,
                                 "remove snapshot files that were not written by plexus from the run directory");
    StoredCell c{group_name, 0, {}, detail::stored_node_field(group, "positions", 1, name), {}};
    c.triangle_array = detail::stored_node_field(group, "triangles", 1, name).array;
    c.triangles = c.triangle_array.dims.front();
    for (const std::string& field : h5::link_names(group)) {
      if (field != "positions" && field != "triangles") c.fields.push_back(detail::stored_node_field(group, field, 1, name));
    }
    cells.push_back(std::move(c));
  }
  return cells;
}

}  // namespace

CellSeriesWriter::CellSeriesWriter(fs::path run_dir, Precision precision)
    : CellSeriesWriter(NoIndexYet{}, std::move(run_dir), precision) {
  write_index();
}

CellSeriesWriter::CellSeriesWriter(NoIndexYet, fs::path run_dir, Precision precision)
    : run_dir_(std::move(run_dir)), precision_(precision) {
  prepare_output_directory(run_dir_);
}

CellSeriesWriter CellSeriesWriter::resume(fs::path run_dir, Precision precision, std::int64_t restart_step) {
  CellSeriesWriter writer(NoIndexYet{}, std::move(run_dir), precision);
  const auto read = [](hid_t file, const detail::StoredSnapshot& s) -> Snapshot {
    const std::vector<StoredCell> cells = stored_cells(file, s.file);
    const double time = h5::read_double_attribute(file, "time");
    return {time, snapshot_xml(s.file, time, cells)};
  };
  writer.last_step_ = detail::read_stored_series(writer.run_dir_, "cells", restart_step, writer.snapshots_, read);
  writer.write_index();
  return writer;
}

fs::path CellSeriesWriter::write(std::int64_t step, double time, std::span<const CellSurface> cells) {
  detail::check_snapshot_order("cell output", step, time, last_step_, snapshots_);
  std::set<std::int64_t> ids;
  for (const CellSurface& c : cells) {
    check_cell(c);
    if (!ids.insert(c.id).second) {
      throw Error("cell output: cell id " + std::to_string(c.id) + " given twice", "give every cell its own id");
    }
  }

  const std::string name = detail::snapshot_name("cells", step);
  const fs::path path = run_dir_ / name;
  std::vector<StoredCell> stored;
  detail::write_snapshot_file(path, step, time, [&](hid_t file) {
    h5::write_attribute(file, "cell_count", static_cast<std::int64_t>(cells.size()));
    for (const CellSurface& c : cells) {
      const std::string group_name = "cell_" + std::to_string(c.id);
      h5::Handle group = h5::create_group(file, group_name);
      h5::write_attribute(group, "id", c.id);
      const std::size_t nodes = c.positions.size() / 3;
      const std::size_t triangles = c.triangles.size() / 3;
      const NodeField positions{"positions", "m", 3, c.positions};
      const xdmf::NodeAttribute x = detail::write_node_field(group, "positions", positions, {nodes}, precision_, name);
      const std::vector<hsize_t> tri_dims{triangles, 3};
      h5::write_dataset(group, "triangles", H5T_STD_I32LE, H5T_NATIVE_INT32, c.triangles.data(), tri_dims);
      std::vector<xdmf::NodeAttribute> fields;
      for (const NodeField& f : c.node_fields) {
        fields.push_back(detail::write_node_field(group, f.name, f, {nodes}, precision_, name));
      }
      stored.push_back({group_name, triangles,
                        {name, "/" + group_name + "/triangles", {triangles, 3}, xdmf::NumberType::Int, 4}, x,
                        std::move(fields)});
    }
  });
  snapshots_.push_back({time, snapshot_xml(name, time, stored)});
  last_step_ = step;
  write_index();
  return path;
}

void CellSeriesWriter::write_index() const {
  detail::write_series_index(index_path(), "cells", snapshots_);
}

}  // namespace plexus::io

#include <plexus/io/fluid_output.hpp>

#include "snapshot.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/files.hpp>

#include <cmath>
#include <set>

namespace plexus::io {

namespace fs = std::filesystem;

namespace detail {

std::string fluid_grid_xml(const std::string& file, double time, const UniformGrid& g,
                           const std::vector<xdmf::NodeAttribute>& fields) {
  const auto [nx, ny, nz] = g.nodes;
  const std::string d = xdmf::number(g.dx);
  return "      <Grid Name=\"" + file.substr(0, file.size() - 3) + "\" GridType=\"Uniform\">\n"
         "        <Time Value=\"" + xdmf::number(time) + "\"/>\n"
         "        <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" + xdmf::dims_text({nz, ny, nx}) + "\"/>\n"
         "        <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n"
         "          <DataItem Name=\"Origin\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" +
         xdmf::number(g.origin[2]) + " " + xdmf::number(g.origin[1]) + " " + xdmf::number(g.origin[0]) +
         "</DataItem>\n"
         "          <DataItem Name=\"Spacing\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" +
         d + " " + d + " " + d + "</DataItem>\n"
         "        </Geometry>\n" +
         xdmf::attributes(fields, "        ") +
         "      </Grid>\n";
}

}  // namespace detail

FluidSeriesWriter::FluidSeriesWriter(fs::path run_dir, UniformGrid grid, Precision precision)
    : FluidSeriesWriter(NoIndexYet{}, std::move(run_dir), grid, precision) {
  write_index();
}

FluidSeriesWriter::FluidSeriesWriter(NoIndexYet, fs::path run_dir, UniformGrid grid, Precision precision)
    : run_dir_(std::move(run_dir)), grid_(grid), precision_(precision) {
  if (grid_.node_count() == 0) {
    throw Error("fluid output: the grid has " + std::to_string(grid_.nodes[0]) + " x " +
                    std::to_string(grid_.nodes[1]) + " x " + std::to_string(grid_.nodes[2]) + " nodes",
                "give at least one node along each axis");
  }
  if (!(grid_.dx > 0) || !std::isfinite(grid_.dx)) {
    throw Error("fluid output: node spacing dx = " + xdmf::number(grid_.dx) + " m", "give a positive dx in metres");
  }
  prepare_output_directory(run_dir_);
}

fs::path FluidSeriesWriter::write(std::int64_t step, double time, std::span<const NodeField> fields) {
  detail::check_snapshot_order("fluid output", step, time, last_step_, snapshots_);
  std::set<std::string> names;
  for (const NodeField& f : fields) {
    detail::check_field(f, grid_.node_count(), "fluid output");
    if (!names.insert(f.name).second) {
      throw Error("fluid output: field '" + f.name + "' given twice", "pass each field once per snapshot");
    }
  }

  const std::string name = detail::snapshot_name("fluid", step);
  const fs::path path = run_dir_ / name;
  const auto [nx, ny, nz] = grid_.nodes;
  std::vector<xdmf::NodeAttribute> stored;
  detail::write_snapshot_file(path, step, time, [&](hid_t file) {
    detail::write_grid_attributes(file, grid_);
    for (const NodeField& f : fields) {
      stored.push_back(detail::write_node_field(file, f.name, f, {nz, ny, nx}, precision_, name));
    }
  });

  add_to_index(step, time, name, stored);
  return path;
}

void FluidSeriesWriter::add_to_index(std::int64_t step, double time, const std::string& file,
                                     const std::vector<xdmf::NodeAttribute>& stored) {
  snapshots_.push_back({time, detail::fluid_grid_xml(file, time, grid_, stored)});
  last_step_ = step;
  write_index();
}

FluidSeriesWriter FluidSeriesWriter::resume(fs::path run_dir, UniformGrid grid, Precision precision,
                                            std::int64_t restart_step) {
  FluidSeriesWriter writer(NoIndexYet{}, std::move(run_dir), grid, precision);
  const auto read = [&](hid_t file, const detail::StoredSnapshot& s) -> Snapshot {
    const std::vector<double> nodes = h5::read_double_array_attribute(file, "nodes");
    const std::vector<double> origin = h5::read_double_array_attribute(file, "origin");
    if (nodes != std::vector<double>{double(grid.nodes[0]), double(grid.nodes[1]), double(grid.nodes[2])} ||
        h5::read_double_attribute(file, "dx") != grid.dx ||
        origin != std::vector<double>(grid.origin.begin(), grid.origin.end())) {
      throw Error("fluid output: " + s.file + " in " + writer.run_dir_.string() + " holds another grid",
                  "resume into the run directory of the checkpoint, or start a new run directory");
    }
    std::vector<xdmf::NodeAttribute> stored;
    for (const std::string& name : h5::link_names(file)) stored.push_back(detail::stored_node_field(file, name, 3, s.file));
    const double time = h5::read_double_attribute(file, "time");
    return {time, detail::fluid_grid_xml(s.file, time, grid, stored)};
  };
  writer.last_step_ = detail::read_stored_series(writer.run_dir_, "fluid", restart_step, writer.snapshots_, read);
  writer.write_index();
  return writer;
}

void FluidSeriesWriter::write_index() const {
  detail::write_series_index(index_path(), "fluid", snapshots_);
}

}  // namespace plexus::io

// Fluid snapshots: one HDF5 file per output step, indexed by fluid.xdmf (a temporal collection
// of 3DCoRectMesh grids) that ParaView opens as it is.
//
// fluid_<step>.h5 (step zero-padded to 8 digits) holds
//   /<field>     dense array (nz, ny, nx) or (nz, ny, nx, 3), x fastest; attribute "unit"
//   attributes   time [s], step, dx [m], origin [m] (x, y, z), nodes (nx, ny, nz), and the
//                units "time_unit", "dx_unit", "origin_unit"
#pragma once
#include <plexus/io/field.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace plexus::io {

namespace xdmf {
struct NodeAttribute;
}

// A uniform Cartesian grid of nodes: node (i, j, k) sits at origin + dx * (i, j, k).
struct UniformGrid {
  std::array<std::size_t, 3> nodes{0, 0, 0};  // nx, ny, nz
  double dx = 0;                              // node spacing [m]
  std::array<double, 3> origin{0, 0, 0};      // position of node (0, 0, 0) [m]
  std::size_t node_count() const { return nodes[0] * nodes[1] * nodes[2]; }
};

class FluidSeriesWriter {
 public:
  // Prepares run_dir and writes an empty fluid.xdmf. Throws plexus::Error if the directory is
  // not writable or the grid is empty.
  FluidSeriesWriter(std::filesystem::path run_dir, UniformGrid grid, Precision precision = Precision::float64);

  // Continues the series of a run restarted from a checkpoint taken at `restart_step`: the index
  // is rebuilt from the fluid_<step>.h5 files in run_dir with step <= restart_step (later ones
  // belong to the abandoned continuation; they drop out of the index and are replaced when the
  // run reaches their steps again). Throws plexus::Error if a snapshot has another grid.
  static FluidSeriesWriter resume(std::filesystem::path run_dir, UniformGrid grid, Precision precision,
                                  std::int64_t restart_step);

  // Writes exactly `fields` (node-major, x fastest: node (i, j, k) is n = i + nx * (j + ny * k))
  // to fluid_<step>.h5 through a temporary file and rename, then rewrites fluid.xdmf atomically.
  // Steps and times must increase. Returns the path of the snapshot.
  std::filesystem::path write(std::int64_t step, double time, std::span<const NodeField> fields);

  const UniformGrid& grid() const { return grid_; }
  std::filesystem::path index_path() const { return run_dir_ / "fluid.xdmf"; }

 private:
  struct Snapshot {
    double time;
    std::string grid_xml;  // the <Grid> element of this snapshot in the index
  };
  struct NoIndexYet {};
  FluidSeriesWriter(NoIndexYet, std::filesystem::path run_dir, UniformGrid grid, Precision precision);
  void write_index() const;
  // Appends the snapshot `file` (its datasets `stored`) to the index and rewrites it.
  void add_to_index(std::int64_t step, double time, const std::string& file,
                    const std::vector<xdmf::NodeAttribute>& stored);
  friend class FluidSeriesWriterMpi;  // rank 0 keeps the index of the snapshots all ranks write

  std::filesystem::path run_dir_;
  UniformGrid grid_;
  Precision precision_;
  std::vector<Snapshot> snapshots_;
  std::int64_t last_step_ = -1;
};

}  // namespace plexus::io

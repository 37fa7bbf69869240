// Cell snapshots: one HDF5 file per output step with every cell's triangulated surface,
// indexed by cells.xdmf (a temporal collection of spatial collections, one Triangle grid per cell).
//
// cells_<step>.h5 (step zero-padded to 8 digits) holds, for each cell id,
//   /cell_<id>/positions   (N, 3) node positions [m]
//   /cell_<id>/triangles   (M, 3) int32 node indices
//   /cell_<id>/<field>     (N) or (N, 3) per-node values (forces, velocities), attribute "unit"
//   attributes             time [s], step, cell_count; each group: id
#pragma once
#include <plexus/io/field.hpp>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace plexus::io {

struct CellSurface {
  std::int64_t id = 0;
  std::span<const double> positions;        // N x 3, x y z per node [m]
  std::span<const std::int32_t> triangles;  // M x 3 node indices into positions
  std::vector<NodeField> node_fields;       // optional, e.g. {"force", "N", 3, forces}
};

class CellSeriesWriter {
 public:
  // Prepares run_dir and writes an empty cells.xdmf; throws plexus::Error if not writable.
  explicit CellSeriesWriter(std::filesystem::path run_dir, Precision precision = Precision::float64);

  // Continues the series of a run restarted from a checkpoint taken at `restart_step`: the index
  // is rebuilt from the cells_<step>.h5 files in run_dir with step <= restart_step.
  static CellSeriesWriter resume(std::filesystem::path run_dir, Precision precision, std::int64_t restart_step);

  // Writes `cells` to cells_<step>.h5 through a temporary file and rename, then rewrites
  // cells.xdmf atomically. Steps and times must increase; ids must be unique. Returns the path.
  std::filesystem::path write(std::int64_t step, double time, std::span<const CellSurface> cells);

  std::filesystem::path index_path() const { return run_dir_ / "cells.xdmf"; }

 private:
  struct Snapshot {
    double time;
    std::string grid_xml;  // the spatial collection of this snapshot in the index
  };
  struct NoIndexYet {};
  CellSeriesWriter(NoIndexYet, std::filesystem::path run_dir, Precision precision);
  void write_index() const;

  std::filesystem::path run_dir_;
  Precision precision_;
  std::vector<Snapshot> snapshots_;
  std::int64_t last_step_ = -1;
};

}  // namespace plexus::io

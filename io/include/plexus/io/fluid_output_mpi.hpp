// Fluid snapshots written by the ranks of an MPI communicator together: the same fluid_<step>.h5
// and fluid.xdmf as FluidSeriesWriter (fluid_output.hpp, docs/output.md), through parallel HDF5
// (MPI-IO, collective), each rank writing a band of z-planes of every field, so that no rank
// holds a whole field. Rank 0 alone keeps and writes the index. Only in plexus::io_mpi (built
// against the parallel HDF5; docs/fluid.md, "Output on several ranks").
#pragma once
#include <mpi.h>

#include <plexus/io/fluid_output.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>

namespace plexus::io {

class FluidSeriesWriterMpi {
 public:
  // Collective. Rank 0 prepares run_dir and its index: a new series, or with restart_step the
  // series of a run restarted there, continued (FluidSeriesWriter::resume). Throws plexus::Error
  // as FluidSeriesWriter does.
  FluidSeriesWriterMpi(MPI_Comm comm, std::filesystem::path run_dir, UniformGrid grid,
                       Precision precision = Precision::float64, std::optional<std::int64_t> restart_step = {});

  // Collective: every rank gives the same names, units and components, each with the values of
  // the z-planes [planes[0], planes[1]) only (x fastest, node (i, j, k) of the band at
  // i + nx * (j + ny * (k - planes[0]))); the ranks' bands cover each plane once. Writes
  // fluid_<step>.h5 through a temporary file and rename, then rank 0 rewrites fluid.xdmf.
  // Steps and times must increase (rank 0 throws otherwise; on several ranks the job then aborts,
  // team.hpp). Returns the path of the snapshot.
  std::filesystem::path write(std::int64_t step, double time, std::span<const NodeField> band,
                              std::array<std::size_t, 2> planes);

  const UniformGrid& grid() const { return grid_; }

 private:
  MPI_Comm comm_;
  int rank_ = 0;
  std::filesystem::path run_dir_;
  UniformGrid grid_;
  Precision precision_;
  std::optional<FluidSeriesWriter> index_;  // rank 0's: it checks the order of the snapshots
};

}  // namespace plexus::io

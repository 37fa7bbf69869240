// plexus-fluid on several MPI ranks (docs/fluid.md, "Running the fluid on several ranks").
// Rank 0 is the participant: it alone talks to the coupler, with the protocol unchanged, and
// tells the other ranks (the followers) what to do next by MPI: spread these forces, step,
// send the root your cells, finish. Every rank builds the same solver (the same bricks and cell
// ids) without populations, allocates those of its own bricks and their ghost layer, reads its
// start into them (start.hpp: no rank holds the whole lattice's populations), and sweeps its share; the
// forces are spread on every rank from the same arrays in the same order, so each cell's force
// sums in the single-process order; the velocities are interpolated on rank 0 from the stencil
// cells' velocities, which their owners send it after each step. So every number rank 0 sends
// the coupler or writes is the single process's, bit for bit.
// Without MPI (or started without mpirun) FluidTeam is one rank and calls the solver directly.
#pragma once
#include <algorithm>
#include <cstdlib>
#include <functional>
#include <string>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "plexus/fluid/ibm.hpp"
#include "plexus/fluid/solver.hpp"
#include "start.hpp"

#ifdef PLEXUS_HAVE_MPI
#include <mpi.h>

#include <map>

#include "plexus/fluid/ranks.hpp"
#include "plexus/io/fluid_output_mpi.hpp"
#endif

namespace plexus::fluid {

class FluidTeam {
 public:
  // True when a launcher of MPI jobs started this process (OpenMPI's mpirun, Slurm's srun, or
  // any PMIx launcher): only then is MPI initialised, so the single-process fluid never
  // touches MPI.
  static bool launched_by_mpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
      if (std::getenv(v)) return true;
    return false;
  }
  // Whether this binary can run as one of several ranks (built with PLEXUS_MPI).
  static constexpr bool has_mpi() {
#ifdef PLEXUS_HAVE_MPI
    return true;
#else
    return false;
#endif
  }
  // The job size the launcher announced (1 if none): a binary without MPI started as one of
  // several ranks must refuse, or each rank would join the coupler as the fluid.
  static int launcher_size() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
      if (const char* n = std::getenv(v)) return std::max(1, std::atoi(n));
    return 1;
  }

  FluidTeam() = default;
#ifdef PLEXUS_HAVE_MPI
  explicit FluidTeam(MPI_Comm comm) : comm_(comm) {
    MPI_Comm_rank(comm, &rank_);
    MPI_Comm_size(comm, &size_);
  }
#endif
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool several() const { return size_ > 1; }

  // Rank 0, with its solver built (Storage::deferred on several ranks, whole on one): the followers
  // build the same solver, the bricks are shared out, and every rank loads its part of `from`
  // (load_start). A rank that fails to load makes rank 0 throw its error (naming the rank); the
  // followers then wait for rank 0 to end the job. Collective with follow().
  // check_interval: the steps between two stability checks (a reduction over the ranks).
  Started start(const Geometry& geometry, const FluidParams& params, DeltaKernel kernel, FluidSolver& solver,
                int check_interval, const StartFrom& from);
  // Rank 0, before start(): the sweep overlaps the halo exchange on every rank (plexus-fluid
  // --overlap; HaloExchange::overlap). The same results either way, bit for bit.
  void overlap_sweep(bool on) { overlap_ = on; }
  // The followers' side: build, then obey rank 0 until it says finish. Returns on finish.
  void follow();

  // Rank 0: the points' forces onto the grid, on every rank.
  std::size_t spread(DeltaKernel kernel, std::span<const double> positions, std::span<const double> forces,
                     FluidSolver& solver);
  // Rank 0: one step on every rank; then rank 0 holds the velocity of every cell the
  // interpolation reads (the cells the forces were spread to) and, every check_interval steps,
  // the worst cell of all ranks.
  void step(FluidSolver& solver);
  // Rank 0, after a step that ended on a multiple of check_interval: what check_stability()
  // finds on the whole lattice.
  std::optional<Instability> check_stability(const FluidSolver& solver) const;
  // What an output writes (docs/output.md) and the lattice-to-SI scales of its moments.
  struct FieldOutput {
    bool velocity = false, pressure = false, solid = false;
    double velocity_scale = 1, pressure_scale = 1;  // m/s and Pa per lattice unit
    double rho0 = 1;                                 // the reference density (lattice units)
  };
  // Rank 0 of several: every rank writes its band of z-planes of the fields into
  // dir/fluid_<step>.h5 (FluidRanks::field_band, io::FluidSeriesWriterMpi: parallel HDF5), so no
  // rank holds a whole field; rank 0 indexes it in dir/fluid.xdmf, continuing the series of a
  // run restarted at restart_step. The same files as one process's. Returns the snapshot's path.
  std::string write_fields(const std::string& dir, std::optional<std::int64_t> restart_step, std::int64_t step,
                           double time, const FieldOutput& what);
  // Rank 0 of several: each rank's output_bytes_peak() (FluidRanks) against its band and the
  // whole fields, one line a rank, for the log.
  std::string output_summary();
  // Rank 0 of several: every rank writes the states of its cells to dir/checkpoint_file(rank)
  // (datasets `cells`, indices into fluid_slots(), and `states`; attributes steps_done, step,
  // rank, ranks, fluid_cells); returns the files' names once all are written.
  std::vector<std::string> checkpoint(const std::string& dir, std::int64_t step);
  static std::string checkpoint_file(int rank) { return rank_file(rank); }
  // Rank 0: the followers finish (BYE, or rank 0 leaves on an error).
  void finish();

  // This rank's decomposition figures, for the log.
  std::string summary() const;

 private:
  enum Op : int { op_spread = 1, op_step, op_write_fields, op_checkpoint, op_finish };
  void command(Op op);
  int next_command();
  void step_here(FluidSolver& solver, int check_interval);
  void write_checkpoint(const std::string& dir, std::int64_t step);
  Started load_here(const StartFrom& from, FluidSolver& solver);
  struct FieldOrder;
  std::string write_fields_here(const FieldOrder& order);
  int rank_ = 0, size_ = 1;
#ifdef PLEXUS_HAVE_MPI
  static void broadcast_order(FieldOrder& order, MPI_Comm comm);
  std::map<std::string, io::FluidSeriesWriterMpi> writers_;  // by directory, on every rank
  std::vector<std::uint64_t> output_peaks_;                  // rank 0: each rank's output_bytes_peak()
  MPI_Comm comm_ = MPI_COMM_NULL;
  std::unique_ptr<FluidRanks> ranks_;
  std::unique_ptr<FluidSolver> own_solver_;  // the followers'
  DeltaKernel kernel_ = DeltaKernel::Cosine4;
#endif
  int check_interval_ = 0;
  bool overlap_ = false;
  WorstCell worst_;  // of the last stability check
  bool finished_ = false;
};

// p - p0 = c_s^2 (rho - rho0) (seed eq. 7), relative to the reference pressure, [Pa] with
// `scale`; 0 in solid cells. The output's pressure on one rank and on several.
inline double output_pressure(bool solid, double rho, double rho0, double scale) {
  return solid ? 0.0 : (1.0 / 3.0) * (rho - rho0) * scale;
}

// main() of an MPI job: initialises MPI; rank 0 runs `participant` (its exit code), the others
// follow(). A rank that fails aborts the whole job (MPI_Abort), naming itself, so that no rank
// waits for a partner that is gone; mpirun then ends every rank, and the coupler sees the fluid
// leave. Without MPI: runs `participant` on one rank.
int run_ranks(int& argc, char**& argv, const std::function<int(FluidTeam&)>& participant);

}  // namespace plexus::fluid

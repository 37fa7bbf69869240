// The fluid solver on the ranks of an MPI communicator (docs/fluid.md, "Running the fluid on
// several ranks"). Every rank builds the same solver from the same geometry (Storage::deferred:
// without populations); FluidRanks then decomposes its fluid bricks by fluid cells (partition.hpp),
// computes this rank's lists of the halo plan (solver.hpp) and hands the solver this rank's share
// and an MPI halo exchange: the solver holds only the populations of its bricks and their ghost
// layer, and from then on step() on every rank, in lockstep, is the single-process step, bit for bit. Constructing, gathering and reducing are
// collective: every rank calls them in the same order with the same arguments.
#pragma once
#include <mpi.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "plexus/fluid/partition.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

// Non-blocking halo exchange of one rank: start() posts an Irecv from and packs and Isends to
// each peer of the plan's lists for that phase (tag = phase), finish() waits for all and unpacks,
// progress() tests them (MPI_Testall). Phases with no list on any rank exchange nothing at all (the
// plan is the same on every rank).
class MpiHaloExchange final : public HaloExchange {
 public:
  MpiHaloExchange(MPI_Comm comm, const HaloPlan& plan);
  void start(int phase, double* populations) override;
  void finish(int phase, double* populations) override;
  void progress() override;
  // Indices of the whole storage, as the plan lists them (also after hold()).
  std::vector<std::uint32_t> sent(int phase) const override;
  // The plan's indices (of the whole storage) into the solver's held populations, once distributed.
  void hold(const FluidSolver& solver);
  std::size_t bytes_sent_per_step() const { return bytes_per_cycle_ / 2; }  // this rank
  double seconds_in_exchange() const { return seconds_; }                  // this rank, so far
  double seconds_packing() const { return packing_seconds_; }  // of those, copying into and out of the buffers

 private:
  struct Peer {
    int rank;
    std::vector<std::uint32_t> send, receive;
    std::vector<double> send_buffer, receive_buffer;
  };
  MPI_Comm comm_;
  std::vector<Peer> peers_[HaloPlan::phases];
  std::vector<std::uint32_t> sent_[HaloPlan::phases];  // whole-storage indices, for the solver's distribute()
  std::vector<MPI_Request> requests_;
  std::size_t bytes_per_cycle_ = 0;
  double seconds_ = 0, packing_seconds_ = 0;
};

class FluidRanks {
 public:
  // owner: one rank per fluid brick to use instead of decompose_bricks() (tests: any
  // assignment must give the single-process result).
  FluidRanks(MPI_Comm comm, FluidSolver& solver, std::span<const int> owner = {});
  int rank() const { return rank_; }
  int size() const { return size_; }
  const Decomposition& decomposition() const { return decomposition_; }
  std::size_t halo_populations_per_step() const { return halo_per_step_; }  // all ranks
  const MpiHaloExchange& halo() const { return halo_; }
  // The sweep's overlap (HaloExchange::overlap, progress_every): off, no progress calls, unless set.
  void overlap(bool on, std::size_t progress_every = 0) {
    halo_.overlap = on;
    halo_.progress_every = progress_every;
  }
  const FluidSolver& solver() const { return solver_; }

  // Every rank sends root the velocities of the cells of its `cells` it owns, which root then
  // holds (FluidSolver::hold_velocity): its velocity() of them is the single process's. Each
  // rank's own list: its ForceField::touched, the held cells it spread forces to, so that the
  // owners together send every cell the interpolation after a step reads (at the positions the
  // forces were spread from). Collective: one MPI_Gather of the counts, then the sends.
  void gather(std::span<const std::int32_t> cells, int root = 0);
  // Output without a whole field on any rank (docs/fluid.md, "Output on several ranks"): rank r
  // writes the z-planes band_planes(r) of the box (nz / size each, the first nz % size ranks one
  // more; in rank order they tile the box), and field_band() brings it their moments.
  std::array<std::size_t, 2> band_planes(int rank) const;
  // This rank's band of the dense velocity (3 values a cell) and density fields, as
  // FluidSolver::velocity_field() and density_field() hold them (solid cells 0), from every
  // cell's owner (MPI_Alltoallv, each owner packing its cells in box order).
  struct Band {
    std::array<std::size_t, 2> planes{0, 0};
    std::vector<double> velocity, density;
  };
  Band field_band();
  // The most bytes of field buffers this rank held at once in field_band() so far: its band, the
  // exchange's buffers and its plan (the test of the output on several ranks bounds it,
  // tests/fluid/ranks/output_memory.cmake).
  std::size_t output_bytes_peak() const { return output_bytes_peak_; }
  // Every fluid cell's state (the state_slots values, fluid_slots order) on root; empty elsewhere.
  std::vector<double> gather_states(int root = 0);
  // The worst cell of every rank's worst_cell() (MPI_Allreduce), on every rank.
  WorstCell worst_cell();
  // This rank's cells (indices into fluid_slots(), ascending) and their states (populations_per_cell()
  // values each, in that order): its file of a checkpoint.
  struct OwnedStates {
    std::vector<std::int64_t> cells;
    std::vector<double> states;
  };
  OwnedStates owned_states() const;
  std::size_t populations_per_cell() const { return q_; }

 private:
  // root: `per_cell` values of each cell of `cells`, in list order, each computed by its owner
  // with value(cell, out); other ranks send theirs and get nothing back.
  template <class Value>
  std::vector<double> gather_values(std::span<const std::int32_t> cells, std::size_t per_cell, int root, Value&& value);
  int owner_of(std::int32_t cell) const { return decomposition_.owner[solver_.brick_of(cell)]; }
  // Which cells field_band() sends and where those it receives go, the same at every output: in
  // round r the cells send[send_cells[r n + k] .. send_cells[r n + k + 1]) go to rank k, and the
  // cells from rank k, receive_cells[r n + k] .., land at receive[j] of the band (cells from the
  // band's first plane). Made at the first output by one walk of the lattice.
  struct OutputPlan {
    bool made = false;
    std::size_t rounds = 0;
    std::array<std::size_t, 2> planes{0, 0};
    std::vector<std::size_t> send_cells, receive_cells;
    std::vector<std::int32_t> send;
    std::vector<std::uint32_t> receive;
    std::size_t bytes() const {
      return sizeof(std::size_t) * (send_cells.capacity() + receive_cells.capacity()) + 4 * (send.capacity() + receive.capacity());
    }
  };
  void plan_output();

  MPI_Comm comm_;
  FluidSolver& solver_;
  int rank_ = 0, size_ = 1;
  Decomposition decomposition_;
  HaloPlan plan_;
  std::size_t halo_per_step_ = 0;
  MpiHaloExchange halo_;
  std::size_t q_ = 0;  // populations per cell
  std::size_t output_bytes_peak_ = 0;
  OutputPlan output_plan_;
};

}  // namespace plexus::fluid

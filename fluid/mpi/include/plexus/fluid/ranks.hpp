// The fluid solver on the ranks of an MPI communicator (docs/fluid.md, "Running the fluid on
// several ranks"). Every rank builds the same solver from the same geometry; FluidRanks then
// decomposes its fluid bricks by fluid cells (partition.hpp), computes the halo plan (solver.hpp)
// and hands the solver this rank's share and an MPI halo exchange: from then on step() on every
// rank, in lockstep, is the single-process step, bit for bit. Constructing, gathering and
// sharing are collective: every rank calls them in the same order with the same arguments.
#pragma once
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "plexus/fluid/partition.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

// Non-blocking halo exchange of one rank: after each phase, Irecv from and Isend to each peer of
// the plan's lists for that phase (tag = phase), then wait for all. Phases with no list on any
// rank exchange nothing at all (the plan is the same on every rank).
class MpiHaloExchange final : public HaloExchange {
 public:
  MpiHaloExchange(MPI_Comm comm, const HaloPlan& plan);
  void exchange(int phase, double* populations) override;
  std::size_t bytes_sent_per_step() const { return bytes_per_cycle_ / 2; }  // this rank
  double seconds_in_exchange() const { return seconds_; }                  // this rank, so far

 private:
  struct Peer {
    int rank;
    std::vector<std::uint32_t> send, receive;
    std::vector<double> send_buffer, receive_buffer;
  };
  MPI_Comm comm_;
  std::vector<Peer> peers_[HaloPlan::phases];
  std::vector<MPI_Request> requests_;
  std::size_t bytes_per_cycle_ = 0;
  double seconds_ = 0;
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

  // The owners of `cells` (the same list on every rank) send their state (state_slots) to root,
  // whose copies of these cells are then current: its moments of them are the single process's.
  void gather(std::span<const std::int32_t> cells, int root = 0);
  // Every fluid cell to root (output, checkpoints, the stability check).
  void gather_all(int root = 0) { gather(solver_.fluid_slots(), root); }
  // root's populations to every rank (after a restore on root): with the step count.
  void broadcast_populations(int root = 0);

 private:
  // The state values of the cells of `cells` that `owner` owns, in list order.
  void pack(std::span<const std::int32_t> cells, int owner, std::vector<double>& out) const;
  void unpack(std::span<const std::int32_t> cells, int owner, const double* in);
  std::size_t owned_count(std::span<const std::int32_t> cells, int owner) const;

  MPI_Comm comm_;
  FluidSolver& solver_;
  int rank_ = 0, size_ = 1;
  Decomposition decomposition_;
  HaloPlan plan_;
  std::size_t halo_per_step_ = 0;
  MpiHaloExchange halo_;
  std::vector<std::uint32_t> slots_;  // scratch for state_slots
  std::size_t q_ = 0;                 // populations per cell
};

}  // namespace plexus::fluid

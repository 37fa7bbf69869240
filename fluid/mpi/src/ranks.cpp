// The fluid solver on several MPI ranks (ranks.hpp).
#include "plexus/fluid/ranks.hpp"

#include <algorithm>
#include <string>

#include "plexus/common/error.hpp"

namespace plexus::fluid {

namespace {

void check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw Error(std::string("fluid MPI: ") + what + " failed: " + std::string(text, static_cast<std::size_t>(length)),
              "check the MPI installation and that every rank runs the same scene");
}

HaloPlan plan_of(MPI_Comm comm, FluidSolver& solver, std::span<const int> owner, Decomposition& d) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  const std::vector<BrickWeight> bricks = solver.fluid_bricks();
  d = decompose(solver, size);
  if (!owner.empty()) {
    if (owner.size() != bricks.size())
      throw Error("fluid MPI: " + std::to_string(owner.size()) + " owners for " + std::to_string(bricks.size()) +
                      " fluid bricks",
                  "give one rank per fluid brick of the solver");
    d.owner.assign(owner.begin(), owner.end());
    d.cells_per_rank.assign(static_cast<std::size_t>(size), 0);
    for (std::size_t b = 0; b < bricks.size(); ++b)
      d.cells_per_rank.at(static_cast<std::size_t>(d.owner[b])) += static_cast<std::size_t>(bricks[b].fluid_cells);
  }
  return solver.halo_plan(d.owner, size);
}

int rank_of(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

}  // namespace

MpiHaloExchange::MpiHaloExchange(MPI_Comm comm, const HaloPlan& plan) : comm_(comm) {
  const int me = rank_of(comm);
  for (int phase = 0; phase < HaloPlan::phases; ++phase)
    for (int peer = 0; peer < plan.ranks; ++peer) {
      if (peer == me) continue;
      const auto& send = plan.between(phase, me, peer);
      const auto& receive = plan.between(phase, peer, me);
      if (send.empty() && receive.empty()) continue;
      Peer p{peer, send, receive, std::vector<double>(send.size()), std::vector<double>(receive.size())};
      bytes_per_cycle_ += sizeof(double) * send.size();
      peers_[phase].push_back(std::move(p));
    }
}

void MpiHaloExchange::exchange(int phase, double* f) {
  std::vector<Peer>& peers = peers_[phase];
  if (peers.empty()) return;
  const double t0 = MPI_Wtime();
  requests_.clear();
  for (Peer& p : peers)
    if (!p.receive.empty()) {
      requests_.emplace_back();
      check(MPI_Irecv(p.receive_buffer.data(), static_cast<int>(p.receive.size()), MPI_DOUBLE, p.rank, phase, comm_,
                      &requests_.back()),
            "MPI_Irecv of the halo");
    }
  for (Peer& p : peers)
    if (!p.send.empty()) {
      for (std::size_t k = 0; k < p.send.size(); ++k) p.send_buffer[k] = f[p.send[k]];
      requests_.emplace_back();
      check(MPI_Isend(p.send_buffer.data(), static_cast<int>(p.send.size()), MPI_DOUBLE, p.rank, phase, comm_,
                      &requests_.back()),
            "MPI_Isend of the halo");
    }
  check(MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE), "MPI_Waitall of the halo");
  for (Peer& p : peers)
    for (std::size_t k = 0; k < p.receive.size(); ++k) f[p.receive[k]] = p.receive_buffer[k];
  seconds_ += MPI_Wtime() - t0;
}

FluidRanks::FluidRanks(MPI_Comm comm, FluidSolver& solver, std::span<const int> owner)
    : comm_(comm), solver_(solver), rank_(rank_of(comm)), plan_(plan_of(comm, solver, owner, decomposition_)),
      halo_(comm, plan_) {
  MPI_Comm_size(comm, &size_);
  halo_per_step_ = plan_.populations_per_step();
  solver_.state_slots(solver_.fluid_slots().front(), slots_);
  q_ = slots_.size();
  solver_.distribute(decomposition_.owner, rank_, &halo_);
}

std::size_t FluidRanks::owned_count(std::span<const std::int32_t> cells, int owner) const {
  std::size_t n = 0;
  for (std::int32_t c : cells) n += decomposition_.owner[solver_.brick_of(c)] == owner;
  return n;
}

void FluidRanks::pack(std::span<const std::int32_t> cells, int owner, std::vector<double>& out) const {
  const std::span<const double> f = solver_.populations();
  std::vector<std::uint32_t> slots;
  out.clear();
  for (std::int32_t c : cells)
    if (decomposition_.owner[solver_.brick_of(c)] == owner) {
      solver_.state_slots(c, slots);
      for (std::uint32_t s : slots) out.push_back(f[s]);
    }
}

void FluidRanks::unpack(std::span<const std::int32_t> cells, int owner, const double* in) {
  const std::span<double> f = solver_.mutable_populations();
  for (std::int32_t c : cells)
    if (decomposition_.owner[solver_.brick_of(c)] == owner) {
      solver_.state_slots(c, slots_);
      for (std::uint32_t s : slots_) f[s] = *in++;
    }
}

void FluidRanks::gather(std::span<const std::int32_t> cells, int root) {
  if (size_ == 1 || cells.empty()) return;  // the same list on every rank: all skip alike
  std::vector<double> mine;
  if (rank_ != root) {
    if (owned_count(cells, rank_) == 0) return;  // the root knows it and expects nothing
    pack(cells, rank_, mine);
    check(MPI_Send(mine.data(), static_cast<int>(mine.size()), MPI_DOUBLE, root, HaloPlan::phases, comm_),
          "MPI_Send of the fluid state to the root");
    return;
  }
  std::vector<double> in;
  for (int r = 0; r < size_; ++r) {
    if (r == root) continue;
    in.resize(owned_count(cells, r) * q_);
    if (in.empty()) continue;
    check(MPI_Recv(in.data(), static_cast<int>(in.size()), MPI_DOUBLE, r, HaloPlan::phases, comm_, MPI_STATUS_IGNORE),
          "MPI_Recv of the fluid state on the root");
    unpack(cells, r, in.data());
  }
}

void FluidRanks::broadcast_populations(int root) {
  const std::span<double> f = solver_.mutable_populations();
  std::int64_t steps = solver_.steps_done();
  check(MPI_Bcast(&steps, 1, MPI_INT64_T, root, comm_), "MPI_Bcast of the step count");
  // In pieces of at most 2^30 values (MPI counts are int).
  constexpr std::size_t piece = std::size_t(1) << 30;
  for (std::size_t at = 0; at < f.size(); at += piece)
    check(MPI_Bcast(f.data() + at, static_cast<int>(std::min(piece, f.size() - at)), MPI_DOUBLE, root, comm_),
          "MPI_Bcast of the populations");
  if (rank_ != root) solver_.restore(std::vector<double>(f.begin(), f.end()), steps);
}

}  // namespace plexus::fluid

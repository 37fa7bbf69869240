// The fluid solver on several MPI ranks (ranks.hpp).
#include "plexus/fluid/ranks.hpp"

#include <algorithm>
#include <limits>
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

// The populations every rank sends per step of the two-step cycle, summed (HaloPlan::populations_per_step
// of the whole plan): each rank counts the lists from itself.
std::size_t populations_per_step(MPI_Comm comm, const HaloPlan& plan, int rank) {
  std::uint64_t n = 0;
  for (int phase = 0; phase < HaloPlan::phases; ++phase)
    for (int to = 0; to < plan.ranks; ++to) n += plan.between(phase, rank, to).size();
  check(MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_UINT64_T, MPI_SUM, comm), "MPI_Allreduce of the halo size");
  return static_cast<std::size_t>(n / 2);
}

// decompose() of solver.hpp without the whole storage's table on any rank: each rank plans only
// its own lists (FluidSolver::halo_plan for one rank) for both curves, the ranks sum the halos, so
// every rank keeps the same curve as decompose() and the same lists as the whole plan's.
HaloPlan plan_of(MPI_Comm comm, FluidSolver& solver, std::span<const int> owner, Decomposition& d) {
  int size = 1, rank = 0;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  const std::vector<BrickWeight> bricks = solver.fluid_bricks();
  const int axis = solver.storage().brick_axis;
  if (owner.empty()) {
    d = decompose_bricks(bricks, size, axis, Curve::cells);
    HaloPlan plan = solver.halo_plan(d.owner, size, rank);
    if (size == 1) return plan;
    Decomposition rows = decompose_bricks(bricks, size, axis, Curve::rows);
    HaloPlan other = solver.halo_plan(rows.owner, size, rank);
    const std::size_t over_cells = populations_per_step(comm, plan, rank);
    if (populations_per_step(comm, other, rank) < over_cells) {
      d = std::move(rows);
      return other;
    }
    return plan;
  }
  if (owner.size() != bricks.size())
    throw Error("fluid MPI: " + std::to_string(owner.size()) + " owners for " + std::to_string(bricks.size()) +
                    " fluid bricks",
                "give one rank per fluid brick of the solver");
  d = decompose_bricks(bricks, size, axis, Curve::cells);
  d.owner.assign(owner.begin(), owner.end());
  d.cells_per_rank.assign(static_cast<std::size_t>(size), 0);
  for (std::size_t b = 0; b < bricks.size(); ++b)
    d.cells_per_rank.at(static_cast<std::size_t>(d.owner[b])) += static_cast<std::size_t>(bricks[b].fluid_cells);
  return solver.halo_plan(d.owner, size, rank);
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
  for (int phase = 0; phase < HaloPlan::phases; ++phase) {
    for (int peer = 0; peer < plan.ranks; ++peer)
      if (peer != me) sent_[phase].insert(sent_[phase].end(), plan.between(phase, me, peer).begin(), plan.between(phase, me, peer).end());
    std::sort(sent_[phase].begin(), sent_[phase].end());
    sent_[phase].erase(std::unique(sent_[phase].begin(), sent_[phase].end()), sent_[phase].end());
  }
}

void MpiHaloExchange::start(int phase, double* f) {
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
      const double pack0 = MPI_Wtime();
      for (std::size_t k = 0; k < p.send.size(); ++k) p.send_buffer[k] = f[p.send[k]];
      packing_seconds_ += MPI_Wtime() - pack0;
      requests_.emplace_back();
      check(MPI_Isend(p.send_buffer.data(), static_cast<int>(p.send.size()), MPI_DOUBLE, p.rank, phase, comm_,
                      &requests_.back()),
            "MPI_Isend of the halo");
    }
  seconds_ += MPI_Wtime() - t0;
}

void MpiHaloExchange::progress() {
  if (requests_.empty()) return;
  const double t0 = MPI_Wtime();
  int done = 0;
  check(MPI_Testall(static_cast<int>(requests_.size()), requests_.data(), &done, MPI_STATUSES_IGNORE),
        "MPI_Testall of the halo");
  seconds_ += MPI_Wtime() - t0;
}

void MpiHaloExchange::finish(int phase, double* f) {
  std::vector<Peer>& peers = peers_[phase];
  if (peers.empty()) return;
  const double t0 = MPI_Wtime();
  // Completed requests (progress()) are MPI_REQUEST_NULL now: waiting for them returns at once.
  check(MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE), "MPI_Waitall of the halo");
  requests_.clear();
  const double unpack0 = MPI_Wtime();
  for (Peer& p : peers)
    for (std::size_t k = 0; k < p.receive.size(); ++k) f[p.receive[k]] = p.receive_buffer[k];
  packing_seconds_ += MPI_Wtime() - unpack0;
  seconds_ += MPI_Wtime() - t0;
}

std::vector<std::uint32_t> MpiHaloExchange::sent(int phase) const {
  return sent_[phase];
}

void MpiHaloExchange::hold(const FluidSolver& solver) {
  for (auto& phase : peers_)
    for (Peer& p : phase)
      for (auto* list : {&p.send, &p.receive})
        for (std::uint32_t& index : *list) index = static_cast<std::uint32_t>(solver.stored_index(index));
}

FluidRanks::FluidRanks(MPI_Comm comm, FluidSolver& solver, std::span<const int> owner)
    : comm_(comm), solver_(solver), rank_(rank_of(comm)), plan_(plan_of(comm, solver, owner, decomposition_)),
      halo_(comm, plan_) {
  MPI_Comm_size(comm, &size_);
  halo_per_step_ = populations_per_step(comm, plan_, rank_);
  std::vector<std::uint32_t> slots;
  solver_.state_slots(solver_.fluid_slots().front(), slots);
  q_ = slots.size();
  solver_.distribute(decomposition_.owner, rank_, &halo_);
  halo_.hold(solver_);
}

template <class Value>
std::vector<double> FluidRanks::gather_values(std::span<const std::int32_t> cells, std::size_t per_cell, int root,
                                              Value&& value) {
  std::vector<double> mine;
  if (rank_ != root) {
    for (std::int32_t c : cells)
      if (owner_of(c) == rank_) {
        mine.resize(mine.size() + per_cell);
        value(c, mine.data() + mine.size() - per_cell);
      }
    if (!mine.empty())  // the root knows who owns what and expects nothing from a rank with no cell
      check(MPI_Send(mine.data(), static_cast<int>(mine.size()), MPI_DOUBLE, root, HaloPlan::phases, comm_),
            "MPI_Send of fluid cells to the root");
    return {};
  }
  std::vector<double> out(cells.size() * per_cell);
  std::vector<std::size_t> count(static_cast<std::size_t>(size_), 0);
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const int r = owner_of(cells[k]);
    ++count[static_cast<std::size_t>(r)];
    if (r == root) value(cells[k], out.data() + k * per_cell);
  }
  for (int r = 0; r < size_; ++r) {
    if (r == root || count[static_cast<std::size_t>(r)] == 0) continue;
    mine.resize(count[static_cast<std::size_t>(r)] * per_cell);
    check(MPI_Recv(mine.data(), static_cast<int>(mine.size()), MPI_DOUBLE, r, HaloPlan::phases, comm_, MPI_STATUS_IGNORE),
          "MPI_Recv of fluid cells on the root");
    const double* in = mine.data();
    for (std::size_t k = 0; k < cells.size(); ++k)
      if (owner_of(cells[k]) == r) {
        std::copy_n(in, per_cell, out.data() + k * per_cell);
        in += per_cell;
      }
  }
  return out;
}

void FluidRanks::gather(std::span<const std::int32_t> cells, int root) {
  if (size_ == 1) return;
  constexpr std::size_t per_cell = 4;  // the cell id (exact in a double), ux, uy, uz
  std::vector<double> mine;
  if (rank_ != root)
    for (std::int32_t c : cells)
      if (owner_of(c) == rank_) {
        const std::array<double, 3> v = solver_.velocity(c);
        mine.insert(mine.end(), {static_cast<double>(c), v[0], v[1], v[2]});
      }
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(rank_ == root ? static_cast<std::size_t>(size_) : 0);
  check(MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm_), "MPI_Gather of the velocity counts");
  if (rank_ != root) {
    if (count > 0)
      check(MPI_Send(mine.data(), count, MPI_DOUBLE, root, HaloPlan::phases, comm_), "MPI_Send of velocities to the root");
    return;
  }
  for (int r = 0; r < size_; ++r) {
    const int n = counts[static_cast<std::size_t>(r)];
    if (r == root || n == 0) continue;
    mine.resize(static_cast<std::size_t>(n));
    check(MPI_Recv(mine.data(), n, MPI_DOUBLE, r, HaloPlan::phases, comm_, MPI_STATUS_IGNORE),
          "MPI_Recv of velocities on the root");
    for (std::size_t k = 0; k + per_cell <= mine.size(); k += per_cell)
      solver_.hold_velocity(static_cast<std::int32_t>(mine[k]), {mine[k + 1], mine[k + 2], mine[k + 3]});
  }
}

std::array<std::size_t, 2> FluidRanks::band_planes(int rank) const {
  const std::size_t nz = static_cast<std::size_t>(solver_.geometry().nz), n = static_cast<std::size_t>(size_);
  const std::size_t r = static_cast<std::size_t>(rank), each = nz / n, more = nz % n;
  const std::size_t begin = r * each + std::min(r, more);
  return {begin, begin + each + (r < more ? 1 : 0)};
}

// Each rank sends the moments of its own cells to the ranks whose bands hold them and fills its
// band from what it receives. In rounds, each of at most a sixteenth of every band's planes, so
// that the exchange's buffers are a sixteenth of a band each way (a rank's cells compact, as
// decompose() makes them, or spread evenly, as dealt round robin): a rank holds its band and a
// fraction of it, never a whole field. Both sides take the cells in storage order (fluid_slots),
// as the single process's velocity_field() does: the owner reads its populations brick by brick,
// not a cell's populations scattered over the storage apiece as box order would. Which cells go
// where is the same at every output: OutputPlan, made at the first by one walk of the lattice.
// (Each output walking every cell of the lattice twice a round, as before, took 1.05 s of a
// 2-rank 128^3 box's output: docs/fluid.md, "Output on several ranks".)
void FluidRanks::plan_output() {
  constexpr std::size_t rounds_per_band = 16;
  const Geometry& g = solver_.geometry();
  const std::size_t nz = static_cast<std::size_t>(g.nz), n = static_cast<std::size_t>(size_);
  const std::size_t plane = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
  const std::span<const std::int32_t> cells = solver_.fluid_slots();
  std::size_t most = 0;
  for (int r = 0; r < size_; ++r) most = std::max(most, band_planes(r)[1] - band_planes(r)[0]);
  const std::size_t planes_a_round = std::max<std::size_t>(1, (most + rounds_per_band - 1) / rounds_per_band);
  OutputPlan& o = output_plan_;
  o.rounds = (most + planes_a_round - 1) / planes_a_round;
  o.planes = band_planes(rank_);
  std::vector<std::uint32_t> plane_rank(nz), plane_round(nz);  // whose band a plane is in, in which round
  for (int r = 0; r < size_; ++r) {
    const std::array<std::size_t, 2> p = band_planes(r);
    for (std::size_t z = p[0]; z < p[1]; ++z) {
      plane_rank[z] = static_cast<std::uint32_t>(r);
      plane_round[z] = static_cast<std::uint32_t>((z - p[0]) / planes_a_round);
    }
  }
  // Cells sent to and received from each rank in each round (index round * n + rank).
  o.send_cells.assign(o.rounds * n + 1, 0);
  o.receive_cells.assign(o.rounds * n + 1, 0);
  const auto where = [&](std::int32_t c) {
    const std::size_t z = static_cast<std::size_t>(solver_.coordinates(c)[2]);
    return std::array<std::size_t, 3>{plane_round[z] * n, plane_rank[z], static_cast<std::size_t>(owner_of(c))};
  };
  for (std::int32_t c : cells) {
    const auto [round, band, owner] = where(c);
    if (owner == static_cast<std::size_t>(rank_)) ++o.send_cells[round + band + 1];
    if (band == static_cast<std::size_t>(rank_)) ++o.receive_cells[round + owner + 1];
  }
  for (std::size_t k = 1; k < o.send_cells.size(); ++k) {
    o.send_cells[k] += o.send_cells[k - 1];
    o.receive_cells[k] += o.receive_cells[k - 1];
  }
  o.send.resize(o.send_cells.back());
  o.receive.resize(o.receive_cells.back());
  std::vector<std::size_t> send_at(o.send_cells.begin(), o.send_cells.end() - 1),
      receive_at(o.receive_cells.begin(), o.receive_cells.end() - 1);
  const std::size_t first = o.planes[0] * plane;
  if ((o.planes[1] - o.planes[0]) * plane > std::numeric_limits<std::uint32_t>::max())
    throw Error("fluid MPI: rank " + std::to_string(rank_) + "'s band of the output holds more than 2^32 cells",
                "run on more ranks (each rank writes nz / ranks z-planes of the box)");
  for (std::int32_t c : cells) {
    const auto [round, band, owner] = where(c);
    if (owner == static_cast<std::size_t>(rank_)) o.send[send_at[round + band]++] = c;
    if (band == static_cast<std::size_t>(rank_)) {
      const std::array<int, 3> p = solver_.coordinates(c);
      o.receive[receive_at[round + owner]++] = static_cast<std::uint32_t>(g.index(p[0], p[1], p[2]) - first);
    }
  }
  o.made = true;
}

FluidRanks::Band FluidRanks::field_band() {
  constexpr std::size_t per_cell = 4;  // ux, uy, uz, rho: FluidSolver::moments()
  if (!output_plan_.made) plan_output();
  const OutputPlan& o = output_plan_;
  const Geometry& g = solver_.geometry();
  const std::size_t n = static_cast<std::size_t>(size_);
  const std::size_t plane = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
  const auto count = [](std::size_t values) {
    if (values > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw Error("fluid MPI: a round of the output's exchange holds more than 2^31 values",
                  "run on more ranks (the output's bands are whole z-planes)");
    return static_cast<int>(values);
  };
  Band band;
  band.planes = o.planes;
  const std::size_t band_cells = (band.planes[1] - band.planes[0]) * plane;
  band.velocity.assign(3 * band_cells, 0.0);
  band.density.assign(band_cells, 0.0);
  std::vector<double> sent, received;
  std::vector<int> send_counts(n), receive_counts(n), send_at(n), receive_at(n);
  for (std::size_t k = 0; k < o.rounds; ++k) {
    const std::size_t send_first = o.send_cells[k * n], receive_first = o.receive_cells[k * n];
    for (std::size_t r = 0; r < n; ++r) {
      send_counts[r] = count(per_cell * (o.send_cells[k * n + r + 1] - o.send_cells[k * n + r]));
      receive_counts[r] = count(per_cell * (o.receive_cells[k * n + r + 1] - o.receive_cells[k * n + r]));
      send_at[r] = count(per_cell * (o.send_cells[k * n + r] - send_first));
      receive_at[r] = count(per_cell * (o.receive_cells[k * n + r] - receive_first));
    }
    sent.resize(per_cell * (o.send_cells[(k + 1) * n] - send_first));
    received.resize(per_cell * (o.receive_cells[(k + 1) * n] - receive_first));
    solver_.moments(std::span<const std::int32_t>(o.send).subspan(send_first, o.send_cells[(k + 1) * n] - send_first),
                    sent.data());
    check(MPI_Alltoallv(sent.data(), send_counts.data(), send_at.data(), MPI_DOUBLE, received.data(),
                        receive_counts.data(), receive_at.data(), MPI_DOUBLE, comm_),
          "MPI_Alltoallv of the output's moments");
    const double* in = received.data();
    for (std::size_t j = receive_first; j < o.receive_cells[(k + 1) * n]; ++j, in += per_cell) {
      const std::size_t d = o.receive[j];
      std::copy_n(in, 3, &band.velocity[3 * d]);
      band.density[d] = in[3];
    }
    output_bytes_peak_ =
        std::max(output_bytes_peak_, sizeof(double) * (sent.capacity() + received.capacity() + band.velocity.size() +
                                                       band.density.size()) +
                                         o.bytes());
  }
  return band;
}

std::vector<double> FluidRanks::gather_states(int root) {
  const std::span<const double> f = solver_.populations();
  std::vector<std::uint32_t> slots;
  return gather_values(solver_.fluid_slots(), q_, root, [&](std::int32_t c, double* out) {
    solver_.state_slots(c, slots);
    for (std::uint32_t s : slots) *out++ = f[solver_.stored_index(s)];
  });
}

FluidRanks::OwnedStates FluidRanks::owned_states() const {
  OwnedStates out;
  const std::span<const std::int32_t> cells = solver_.fluid_slots();
  const std::span<const double> f = solver_.populations();
  std::vector<std::uint32_t> slots;
  for (std::size_t k = 0; k < cells.size(); ++k)
    if (owner_of(cells[k]) == rank_) {
      out.cells.push_back(static_cast<std::int64_t>(k));
      solver_.state_slots(cells[k], slots);
      for (std::uint32_t s : slots) out.states.push_back(f[solver_.stored_index(s)]);
    }
  return out;
}

namespace {
void worse_cells(void* in, void* inout, int* count, MPI_Datatype*) {
  const auto* a = static_cast<const WorstCell*>(in);
  auto* b = static_cast<WorstCell*>(inout);
  for (int k = 0; k < *count; ++k) b[k] = WorstCell::worse(a[k], b[k]);
}
}  // namespace

WorstCell FluidRanks::worst_cell() {
  WorstCell worst = solver_.worst_cell();
  if (size_ == 1) return worst;
  MPI_Datatype type;
  MPI_Op op;
  MPI_Type_contiguous(static_cast<int>(sizeof(WorstCell)), MPI_BYTE, &type);
  MPI_Type_commit(&type);
  MPI_Op_create(&worse_cells, 1, &op);  // commutative: worse() is a total order
  const int code = MPI_Allreduce(MPI_IN_PLACE, &worst, 1, type, op, comm_);
  MPI_Op_free(&op);
  MPI_Type_free(&type);
  check(code, "MPI_Allreduce of the stability check");
  return worst;
}

}  // namespace plexus::fluid

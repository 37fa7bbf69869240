// Decomposition of the fluid bricks over ranks (fluid/partition.hpp) and the halo plan of the
// solver (solver.hpp), without MPI.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <numeric>
#include <set>
#include <span>

#include "plexus/common/error.hpp"
#include "plexus/fluid/ibm.hpp"
#include "plexus/fluid/partition.hpp"
#include "plexus/fluid/shapes.hpp"
#include "plexus/fluid/solver.hpp"

using namespace plexus::fluid;

namespace {

// Bricks of 8 cells along x over an nx x ny x nz box, with `cells` fluid cells each (1 .. 8).
std::vector<BrickWeight> box_bricks(int nbx, int ny, int nz, int (*cells)(int, int, int)) {
  std::vector<BrickWeight> b;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nbx; ++x) b.push_back({{8 * x, y, z}, cells(x, y, z)});
  return b;
}

int full(int, int, int) { return 8; }

// The halo plan tests' box: a pillar channel with periodic ends, 48 x 24 x 6 cells, one pillar.
Geometry periodic_pillar_channel() {
  const Pillar pillar{20, 12, 5};
  return pillar_channel({48, 24, 6}, std::span<const Pillar>(&pillar, 1), true, periodic_ends());
}

// The fluid bricks dealt out one by one over `ranks`: nearly every link of every brick crosses ranks.
std::vector<int> dealt_round_robin(const FluidSolver& solver, int ranks) {
  std::vector<int> owner(solver.fluid_bricks().size());
  for (std::size_t b = 0; b < owner.size(); ++b) owner[b] = static_cast<int>(b % static_cast<std::size_t>(ranks));
  return owner;
}
int uneven(int x, int y, int z) { return 1 + (x * 7 + y * 3 + z * 5) % 8; }

}  // namespace

// Mutation: cut by bricks instead of cells (r = k * ranks / bricks) -> the uneven case's imbalance
// exceeds the bound.
TEST(Partition, EveryBrickOwnedOnceAndBalancedByFluidCells) {
  for (Curve curve : {Curve::cells, Curve::rows})
  for (auto weights : {full, uneven})
    for (int ranks : {1, 2, 3, 4, 7, 16}) {
      const auto bricks = box_bricks(6, 20, 14, weights);
      const Decomposition d = decompose_bricks(bricks, ranks, 0, curve);
      ASSERT_EQ(d.owner.size(), bricks.size());
      std::size_t total = 0, sum = 0;
      for (const auto& b : bricks) total += static_cast<std::size_t>(b.fluid_cells);
      for (std::size_t c : d.cells_per_rank) {
        EXPECT_GT(c, 0u);
        sum += c;
      }
      EXPECT_EQ(sum, total);
      for (int r : d.owner) EXPECT_TRUE(r >= 0 && r < ranks);
      // Each cut falls within half a brick of its ideal place: at most one brick (8 cells) more.
      const double mean = double(total) / ranks;
      EXPECT_LE(d.imbalance(), 8.0 / mean + 1e-12) << ranks << " ranks";
      EXPECT_LT(d.imbalance(), 0.01) << ranks << " ranks";
    }
}

// The pieces are consecutive along the curve: every rank's codes form one interval.
TEST(Partition, PiecesAreConsecutiveAlongTheCurve) {
  const auto bricks = box_bricks(5, 17, 9, uneven);
  const Decomposition d = decompose_bricks(bricks, 5, 0, Curve::rows);
  std::vector<std::size_t> order(bricks.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return curve_key(bricks[a].first_cell, 0) < curve_key(bricks[b].first_cell, 0);
  });
  for (std::size_t k = 1; k < order.size(); ++k) EXPECT_LE(d.owner[order[k - 1]], d.owner[order[k]]);
}

TEST(Partition, NoRankEmptyWithFewUnevenBricks) {
  std::vector<BrickWeight> bricks{{{0, 0, 0}, 8}, {{8, 0, 0}, 1}, {{0, 1, 0}, 1}, {{8, 1, 0}, 8}};
  const Decomposition d = decompose_bricks(bricks, 4, 0, Curve::cells);
  for (std::size_t c : d.cells_per_rank) EXPECT_GT(c, 0u);
  EXPECT_THROW(decompose_bricks(bricks, 0, 0, Curve::cells), plexus::Error);
  EXPECT_THROW(decompose_bricks(bricks, 2, 3, Curve::rows), plexus::Error);
}

TEST(Partition, MortonCodeInterleavesXLowest) {
  EXPECT_EQ(morton_code({1, 0, 0}), 1u);
  EXPECT_EQ(morton_code({0, 1, 0}), 2u);
  EXPECT_EQ(morton_code({0, 0, 1}), 4u);
  EXPECT_EQ(morton_code({3, 0, 0}), 9u);
}

// Rows (the two axes after the brick axis) interleaved, then the brick axis within a row.
TEST(Partition, CurveKeyOrdersRowsThenAlongTheBrickAxis) {
  const std::uint64_t row = std::uint64_t(1) << 21;
  EXPECT_EQ(curve_key({5, 0, 0}, 0), 5u);
  EXPECT_EQ(curve_key({0, 1, 0}, 0), row);
  EXPECT_EQ(curve_key({0, 0, 1}, 0), 2 * row);
  EXPECT_EQ(curve_key({0, 3, 0}, 0), 5 * row);
  EXPECT_EQ(curve_key({1, 0, 0}, 2), row);  // brick axis z: rows (x, y), x the lower bit
  EXPECT_EQ(curve_key({0, 1, 0}, 2), 2 * row);
  EXPECT_EQ(curve_key({0, 0, 9}, 2), 9u);
  EXPECT_LT(curve_key({1000, 0, 0}, 0), curve_key({0, 1, 0}, 0));
}

// The halo plan of a pillar channel on 3 ranks: nothing sent to oneself, every list sorted and
// without repeats, and a population is sent only from the rank that writes it. The bit-for-bit
// runs on 1 to 4 ranks are in tests/fluid/mpi.cmake.
TEST(HaloPlan, ListsAreSortedUniqueAndBetweenDifferentRanks) {
  const Geometry geo = periodic_pillar_channel();
  FluidParams p;
  p.tau = 0.8;
  auto solver = make_solver(geo, p);
  const Decomposition d = decompose(*solver, 3);
  const HaloPlan plan = solver->halo_plan(d.owner, 3);
  std::size_t total = 0;
  for (int phase = 0; phase < HaloPlan::phases; ++phase)
    for (int from = 0; from < 3; ++from)
      for (int to = 0; to < 3; ++to) {
        const auto& list = plan.between(phase, from, to);
        if (from == to) {
          EXPECT_TRUE(list.empty());
        }
        EXPECT_TRUE(std::is_sorted(list.begin(), list.end()));
        EXPECT_EQ(std::set<std::uint32_t>(list.begin(), list.end()).size(), list.size());
        total += list.size();
      }
  EXPECT_GT(total, 0u);
  EXPECT_EQ(plan.populations_per_step(), total / 2);
  // One rank: no halo at all.
  const Decomposition one = decompose(*solver, 1);
  EXPECT_EQ(solver->halo_plan(one.owner, 1).populations_per_step(), 0u);
}

// decompose() takes the curve with the smaller halo. Mutation: always Curve::rows -> the long
// channel (rows along x, the flow) gets the larger halo and this fails.
TEST(HaloPlan, DecomposeTakesTheCurveWithTheSmallerHalo) {
  Geometry geo = rectangular_duct({96, 12, 10}, periodic_ends());
  FluidParams p;
  p.tau = 0.8;
  p.brick_axis = 0;  // rows along the flow
  auto solver = make_solver(geo, p);
  const auto halo = [&](const Decomposition& d) { return solver->halo_plan(d.owner, 4).populations_per_step(); };
  const Decomposition cells = decompose_bricks(solver->fluid_bricks(), 4, 0, Curve::cells);
  const Decomposition rows = decompose_bricks(solver->fluid_bricks(), 4, 0, Curve::rows);
  const Decomposition chosen = decompose(*solver, 4);
  EXPECT_EQ(halo(chosen), std::min(halo(cells), halo(rows)));
  EXPECT_NE(halo(cells), halo(rows));
  EXPECT_EQ(chosen.curve, halo(cells) <= halo(rows) ? Curve::cells : Curve::rows);
}

// A rank's own plan (tracking only the populations of its held bricks) has the whole plan's lists
// from and to that rank, and no others: the pillar channel with periodic ends on 3 ranks and the
// bricks dealt out round robin (every kind of link crosses ranks), both brick axes. Mutations
// run: only `rank`'s own accesses recorded, and the sweeps visited only for the rank's own bricks
// (not every brick next to a held one) -> the lists differ and this fails (and fluid_ranks_*).
TEST(HaloPlan, ARanksOwnPlanHasTheWholePlansListsOfThatRank) {
  const Geometry geo = periodic_pillar_channel();
  for (int axis : {0, 2}) {
    FluidParams p;
    p.tau = 0.8;
    p.brick_axis = axis;
    auto solver = make_solver(geo, p, Storage::deferred);
    const std::vector<int> dealt = dealt_round_robin(*solver, 3);
    for (const std::vector<int>& owner : {decompose(*solver, 3).owner, dealt}) {
      const HaloPlan whole = solver->halo_plan(owner, 3);
      for (int rank = 0; rank < 3; ++rank) {
        const HaloPlan mine = solver->halo_plan(owner, 3, rank);
        for (int phase = 0; phase < HaloPlan::phases; ++phase)
          for (int from = 0; from < 3; ++from)
            for (int to = 0; to < 3; ++to) {
              if (from == rank || to == rank) {
                EXPECT_EQ(mine.between(phase, from, to), whole.between(phase, from, to))
                    << "axis " << axis << " rank " << rank << " phase " << phase << " " << from << " -> " << to;
              } else {
                EXPECT_TRUE(mine.between(phase, from, to).empty());
              }
            }
      }
    }
  }
}

// Storage::deferred: no populations until distribute(), then only the held bricks', at rest; the
// solver's high-water mark never saw the whole storage. Mutation run: the constructor allocating
// the whole storage anyway -> the peak is the whole storage's and this fails.
TEST(HaloPlan, ADeferredSolverAllocatesOnlyItsHeldBricks) {
  const Geometry geo = periodic_pillar_channel();
  FluidParams p;
  p.tau = 0.8;
  auto solver = make_solver(geo, p, Storage::deferred);
  EXPECT_EQ(solver->storage().peak_population_bytes, 0u);
  EXPECT_THROW(solver->step(), plexus::Error);
  const Decomposition d = decompose(*solver, 3);
  const std::vector<std::vector<std::uint32_t>> held = solver->held_bricks(d.owner, 3);
  solver->distribute(d.owner, 1, nullptr);
  const std::size_t q = 27, bytes = q * (8 * held[1].size() + 16) * sizeof(double);
  EXPECT_EQ(solver->storage().population_bytes, bytes);
  EXPECT_EQ(solver->storage().peak_population_bytes, bytes);
  EXPECT_LT(bytes, solver->storage().stored_populations * sizeof(double));
  for (std::int32_t cell : solver->fluid_slots()) {
    if (d.owner[solver->brick_of(cell)] == 1) {
      EXPECT_DOUBLE_EQ(solver->density(cell), p.rho0);
    }
  }
}

// The force field of a distributed solver spans its held bricks only, numbered as its held
// populations (ForceField::hold): nothing before distribute(), 25 B a held slot after. Spreading
// on it skips the bricks it does not hold, and each cell it owns gets the single process's force,
// bit for bit (the same adds in the same order), and its velocity (Guo's half-force shift) reads it. Mutation run: the constructor's force_.resize(stride_) for Storage::deferred
// too (the field whole on every rank) -> the peak is the whole storage's and this fails.
TEST(HaloPlan, ADistributedSolverHoldsTheForceFieldOfItsHeldBricksOnly) {
  const Geometry geo = periodic_pillar_channel();
  FluidParams p;
  p.tau = 0.8;
  auto whole = make_solver(geo, p);
  auto solver = make_solver(geo, p, Storage::deferred);
  EXPECT_EQ(solver->storage().peak_force_field_bytes, 0u);
  const Decomposition d = decompose(*solver, 3);
  const std::vector<std::vector<std::uint32_t>> held = solver->held_bricks(d.owner, 3);
  solver->distribute(d.owner, 1, nullptr);
  const std::size_t held_slots = 8 * held[1].size(), stored_slots = whole->storage().stored_populations / 27;
  EXPECT_EQ(solver->storage().peak_force_field_bytes, 25 * held_slots);
  EXPECT_EQ(whole->storage().peak_force_field_bytes, 25 * stored_slots);
  EXPECT_LT(held_slots, stored_slots);

  // Points along the channel, over every rank's bricks.
  std::vector<double> X, F;
  for (int k = 0; k < 40; ++k) {
    X.insert(X.end(), {1.1 * k + 0.3, 5.5 + 0.25 * (k % 7), 2.7 + 0.1 * (k % 5)});
    F.insert(F.end(), {1e-3 * (k % 3 - 1), 2e-3, -1e-3 * (k % 4)});
  }
  EXPECT_EQ(spread_forces(DeltaKernel::Peskin4, X, F, *whole), 0u);
  EXPECT_EQ(spread_forces(DeltaKernel::Peskin4, X, F, *solver), 0u);
  const std::set<std::int32_t> here(solver->force_field().touched.begin(), solver->force_field().touched.end());
  std::size_t owned = 0;
  for (std::int32_t cell : whole->force_field().touched) {
    const bool is_held = std::binary_search(held[1].begin(), held[1].end(), static_cast<std::uint32_t>(cell / 8));
    EXPECT_EQ(here.count(cell), is_held ? 1u : 0u) << "cell " << cell;
    if (d.owner[solver->brick_of(cell)] != 1) continue;
    ++owned;
    const std::size_t i = static_cast<std::size_t>(solver->force_field().index(cell));
    const std::array<double, 3> u = solver->velocity(cell), v = whole->velocity(cell);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(solver->force_field().g[3 * i + a], whole->force_field().g[3 * static_cast<std::size_t>(cell) + a]);
      EXPECT_DOUBLE_EQ(u[a], v[a]) << "cell " << cell << " axis " << a;  // the same force, populations at rest
    }
  }
  EXPECT_GT(owned, 0u);
  EXPECT_LT(here.size(), whole->force_field().touched.size());
  solver->force_field().clear();
  EXPECT_TRUE(solver->force_field().touched.empty());
  for (std::uint8_t t : solver->force_field().is_touched) EXPECT_EQ(t, 0);
}

namespace {
// A rank's exchange without the other ranks: start() records what it would send (the plan's
// lists from `rank`, read through the solver's held indices), finish() receives nothing.
struct RecordingExchange final : HaloExchange {
  const HaloPlan* plan = nullptr;
  const FluidSolver* solver = nullptr;
  int rank = 0;
  std::vector<std::vector<double>> packed;  // per start(), in order
  std::vector<std::uint32_t> sent(int phase) const override {
    std::vector<std::uint32_t> all;
    for (int to = 0; to < plan->ranks; ++to)
      if (to != rank) all.insert(all.end(), plan->between(phase, rank, to).begin(), plan->between(phase, rank, to).end());
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    return all;
  }
  void start(int phase, double* f) override {
    std::vector<double> values;
    for (std::uint32_t whole : sent(phase)) values.push_back(f[solver->stored_index(whole)]);
    packed.push_back(std::move(values));
  }
  void finish(int, double*) override {}
};
}  // namespace

// The overlapped sweep (docs/fluid.md, "Overlapping the exchange with the sweep"): a rank that
// sweeps the bricks writing what it sends, start()s, then sweeps the rest, sends and holds
// exactly what it does with the exchange after the whole sweep: the pillar channel with periodic
// ends on 3 ranks, its bricks decomposed (then some are interior) and dealt round robin, both brick
// axes, 4 steps from a state off rest. Mutation run: the last boundary brick swept after start()
// (the first loop to boundary - 1, the second from there) -> the packed values differ and this
// fails, and so do the fluid_ranks_* runs.
TEST(HaloPlan, TheOverlappedSweepSendsWhatTheSweepBeforeTheExchangeSends) {
  const Geometry geo = periodic_pillar_channel();
  for (int axis : {0, 2}) {
    FluidParams p;
    p.tau = 0.8;
    p.brick_axis = axis;
    p.body_force = {1e-5, 0, 0};
    auto probe = make_solver(geo, p, Storage::deferred);
    const std::vector<int> dealt = dealt_round_robin(*probe, 3);
    const std::vector<int> decomposed = decompose(*probe, 3).owner;
    const std::vector<int>* const cases[] = {&decomposed, &dealt};
    std::size_t interior[2] = {0, 0};  // of the decomposed bricks, all ranks (a small box: a rank may have none)
    for (const std::vector<int>* owners : cases) {
      const std::vector<int>& owner = *owners;
      const HaloPlan plan = probe->halo_plan(owner, 3);
      for (int rank = 0; rank < 3; ++rank) {
        std::unique_ptr<FluidSolver> solvers[2];
        RecordingExchange exchanges[2];
        for (int k = 0; k < 2; ++k) {
          solvers[k] = make_solver(geo, p);
          for (std::int32_t cell : solvers[k]->fluid_slots()) {
            const std::array<int, 3> c = solvers[k]->coordinates(cell);
            solvers[k]->set_equilibrium(cell, 1 + 1e-3 * (c[0] % 5), {1e-3 * (c[1] % 7), 1e-3 * (c[2] % 3), -1e-3 * (c[0] % 4)});
          }
          exchanges[k].plan = &plan;
          exchanges[k].solver = solvers[k].get();
          exchanges[k].rank = rank;
          exchanges[k].overlap = k == 0;
          solvers[k]->distribute(owner, rank, &exchanges[k]);
        }
        const StorageReport s = solvers[0]->storage();
        for (int parity = 0; parity < 2; ++parity) {
          EXPECT_LE(s.boundary_bricks[parity], s.owned_bricks);
          if (owners == &decomposed) {
            EXPECT_GT(s.boundary_bricks[parity], 0u) << "axis " << axis << " rank " << rank;
            interior[parity] += s.owned_bricks - s.boundary_bricks[parity];
          }
        }
        for (int step = 0; step < 4; ++step)
          for (auto& solver : solvers) solver->step();
        ASSERT_EQ(exchanges[0].packed.size(), exchanges[1].packed.size());
        for (std::size_t k = 0; k < exchanges[0].packed.size(); ++k)
          EXPECT_EQ(exchanges[0].packed[k], exchanges[1].packed[k]) << "axis " << axis << " rank " << rank << " start " << k;
        const std::span<const double> a = solvers[0]->populations(), b = solvers[1]->populations();
        EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << "axis " << axis << " rank " << rank;
      }
    }
    EXPECT_GT(interior[0], 0u) << "axis " << axis;
    EXPECT_GT(interior[1], 0u) << "axis " << axis;
  }
}

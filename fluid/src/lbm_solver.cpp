// Lattice Boltzmann solver on the fluid cells' bricks only, with AA-pattern streaming in place.
//
// Storage: bricks of kernels::lanes cells along one axis A (lbm_sweep.hpp), the axis along which
// the geometry needs the fewest stored bricks (the extrusion axis of a mask, the axis of pillars).
// A brick holding a fluid cell is a fluid brick; the bricks next to a fluid brick (26 neighbours,
// wrapped across periodic faces of the two other axes, and one brick beyond the box elsewhere)
// are stored too, as ghost slots; every other brick (solid away from the flow) is neither stored
// nor updated. One array of populations, structure of arrays, f[i * stride + slot],
// slot = 8 * (storage number of the brick) + (position along A mod 8).
//
// AA pattern (Bailey, Myre, Walsh, Lilja & Saar, ICPP 2009, "Accelerating lattice Boltzmann
// fluid flow simulations using graphics processors", sec. 4):
//   even step: read f_i at (i, x), collide, write f*_i to (opposite(i), x) — all local;
//   odd step:  read f_i at (opposite(i), x - c_i), collide, write f*_i to (i, x + c_i).
// Each step reads and writes the same Q slots per cell, so a step moves 2 Q 8 bytes of
// populations per cell (432 B for D3Q27, 304 B for D3Q19) with no write-allocate traffic.
// The slot (i, x + c_i) belongs to the link (x, i) alone. Where x + c_i is not a fluid cell, the
// link's slot is a ghost, and one copy after each sweep closes the link:
//   halfway bounce-back (Ladd, J. Fluid Mech. 271, 285 (1994)), for solid cells, walls, moving
//   walls and the inlet: after an even step (i, x + c_i) <- (opposite(i), x) + delta, after an
//   odd step (opposite(i), x) <- (i, x + c_i) + delta, so f_opp(i)(x, t + 1) = f*_i(x, t) + delta;
//   periodic faces across A: (i, x + c_i) <- (i, image) after an even step, (i, image) <-
//   (i, x + c_i) after an odd one, image = x + c_i wrapped into the box (the rows of the other
//   two axes are wrapped in the brick table itself).
// No copy's source is another's destination, and every source is written by a fluid cell, so the
// copies run in any order. The sweep stores the lanes of fluid cells only (lbm_sweep.hpp), so a
// bounce-back link's two slots are written by its own brick and its copy alone (its ghost, a
// solid lane or a ghost brick, is swept by no one; in an odd step its partner, the cell's own
// slot, is written only by the solid cell's lane, which is not stored): the links with a delta
// are closed right after their brick, by the thread that swept it. Periodic links across A read
// a slot of another brick: they wait for the whole sweep.
// Bounce-back links without a delta (walls, solid cells: nearly all) need no copy at all: the
// odd-step kernel reads and writes the cell's own slots for them (lbm_sweep.hpp), the two copies
// composed, and the even step is local anyway.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <new>
#include <cstdio>
#ifdef _OPENMP
#include <omp.h>
#endif
#include <limits>
#include <string>
#include <unordered_map>

#include <sys/mman.h>

#include "plexus/common/error.hpp"
#include "plexus/fluid/lattice.hpp"
#include "plexus/fluid/lbm_kernels.hpp"
#include "plexus/fluid/lbm_sweep.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

static_assert(ForceField::lanes == kernels::lanes, "the force field's bricks are the storage's");

std::string Instability::message() const {
  char where[160];
  std::snprintf(where, sizeof where, "fluid unstable at step %lld, cell (%d, %d, %d): ",
                static_cast<long long>(step), cell[0], cell[1], cell[2]);
  return where + cause + "; fix: " + fix;
}

namespace {

constexpr double cs = 0.57735026918962576;  // sqrt(1/3)
// Below this many fluid cells a step runs on one thread: forking costs more than it saves.
// Measured on the 400 x 6 x 2 slit of test_spin_up (4800 cells, ~50 us of work per step), on this
// 2-core VM shared with other jobs: one thread 2.4 s, two threads 4.4 s with OMP_WAIT_POLICY=PASSIVE
// and 29 s with GOMP's default spinning (a spinning thread takes the core its partner needs).
constexpr std::size_t parallel_threshold = 32768;

int omp_thread() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// Storage of the populations: aligned to 2 MiB and, on Linux, backed by
// transparent huge pages where the system allows them (madvise mode). A sweep walks Q (odd
// steps: 2 Q) streams, each over up to three z-planes at once: with 4 KiB pages that is more
// pages than the first-level TLB holds. The alignment also puts every block of
// kernels::lanes populations on one cache line.
template <class T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t alignment = std::size_t(2) << 20;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}
  T* allocate(std::size_t n) {
    const std::size_t bytes = (n * sizeof(T) + alignment - 1) / alignment * alignment;
    void* p = ::operator new(bytes, std::align_val_t{alignment});
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only: without huge pages the storage still works
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t{alignment}); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
};

// A link from a fluid cell to a ghost slot, closed after each sweep (see the top of this file):
// after an even step f[ghost] = f[partner] (+ delta), after an odd step f[partner] = f[ghost]
// (+ delta). Population indices fit 32 bits (checked); the links of moving walls and the inlet,
// the only ones with a delta, are kept apart so that the others take 8 bytes.
struct Link {
  std::uint32_t ghost, partner;
};

struct MovingLink {
  std::uint32_t ghost, partner;
  double delta;
};

// Outlet on XMax, zero normal gradient of the velocity with the pressure held at rho0 cs2:
// the populations entering cell x from beyond XMax take the non-equilibrium part and the
// velocity of the upstream cell d = x - e_x and the equilibrium at rho0 (Guo, Zheng & Shi,
// Chinese Phys. 11, 366 (2002), non-equilibrium extrapolation; without the density reference
// a velocity inlet keeps adding mass that nothing removes).
struct OutletCell {
  std::int32_t cell;
  std::int32_t donor;
};

void validate(const Geometry& geo, const FluidParams& p) {
  if (geo.nx <= 0 || geo.ny <= 0 || geo.nz <= 0 ||
      geo.solid.size() != static_cast<std::size_t>(geo.nx) * geo.ny * geo.nz)
    throw Error("fluid geometry: the solid mask has " + std::to_string(geo.solid.size()) +
                    " cells for a box of " + std::to_string(geo.nx) + " x " + std::to_string(geo.ny) +
                    " x " + std::to_string(geo.nz),
                "build the geometry with the generators in shapes.hpp / mask.hpp, one mask value per cell");
  if (!(p.tau > 0.5))
    throw Error("fluid: relaxation time tau = " + num(p.tau) + " must exceed 1/2 (viscosity nu = (tau - 1/2)/3 <= 0)",
                "raise the viscosity or the time step (tau of 0.6 to 2 is usual)");
  if (p.collision == Collision::TRT && !(p.magic > 0))
    throw Error("fluid: TRT magic parameter " + num(p.magic) + " must be positive",
                "use 3/16 (walls exactly halfway for Poiseuille flow)");
  if (!(p.rho0 > 0)) throw Error("fluid: rho0 = " + num(p.rho0) + " must be positive", "use rho0 = 1");
  if (p.brick_axis < -1 || p.brick_axis > 2)
    throw Error("fluid: brick axis " + std::to_string(p.brick_axis) + " is not x, y or z",
                "use 0, 1 or 2, or -1 to let the solver choose");
  const char* names[] = {"XMin", "XMax", "YMin", "YMax", "ZMin", "ZMax"};
  for (int a = 0; a < 3; ++a) {
    const bool lo = geo.faces[2 * a].kind == BoundaryKind::Periodic;
    const bool hi = geo.faces[2 * a + 1].kind == BoundaryKind::Periodic;
    if (lo != hi)
      throw Error(std::string("fluid boundaries: face ") + names[lo ? 2 * a : 2 * a + 1] +
                      " is periodic but its opposite face is not",
                  "make both faces of the axis periodic, or neither");
  }
  for (int f = 0; f < 6; ++f) {
    const FaceBoundary& b = geo.faces[f];
    if (b.kind == BoundaryKind::VelocityInlet && f != static_cast<int>(Face::XMin))
      throw Error(std::string("fluid boundaries: velocity inlet on face ") + names[f],
                  "put the inlet on XMin (the flow runs along +x)");
    if (b.kind == BoundaryKind::Outlet && f != static_cast<int>(Face::XMax))
      throw Error(std::string("fluid boundaries: outlet on face ") + names[f], "put the outlet on XMax");
    double speed = 0;
    if (b.kind == BoundaryKind::MovingWall)
      speed = std::sqrt(b.wall_velocity[0] * b.wall_velocity[0] + b.wall_velocity[1] * b.wall_velocity[1] +
                        b.wall_velocity[2] * b.wall_velocity[2]);
    if (b.kind == BoundaryKind::VelocityInlet) speed = std::abs(b.peak_velocity);
    if (speed / cs > p.mach_limit)
      throw Error(std::string("fluid boundaries: the velocity on ") + names[f] + " is " + num(speed) +
                      " lattice units, Mach " + num(speed / cs) + " > limit " + num(p.mach_limit),
                  "lower the velocity, refine the grid (smaller dx) or shorten the time step; in lattice units "
                  "keep it below " + num(p.mach_limit * cs));
  }
  if (geo.face(Face::XMin).kind == BoundaryKind::VelocityInlet &&
      geo.inlet_profile.size() != static_cast<std::size_t>(geo.ny) * geo.nz)
    throw Error("fluid boundaries: the inlet profile has " + std::to_string(geo.inlet_profile.size()) +
                    " values, the XMin plane " + std::to_string(geo.ny * geo.nz),
                "fill Geometry::inlet_profile with the generators in inlet.hpp");
  if (geo.face(Face::XMax).kind == BoundaryKind::Outlet && geo.nx < 2)
    throw Error("fluid boundaries: an outlet needs nx >= 2, the box has nx = " + std::to_string(geo.nx),
                "lengthen the domain along x");
}

template <class L>
class LbmSolver final : public FluidSolver {
 public:
  LbmSolver(const Geometry& geometry, const FluidParams& params, Storage storage)
      : geo_(geometry), params_(params), relax_(kernels::relaxation(params.tau, params.magic)) {
    has_body_force_ = params_.body_force[0] != 0 || params_.body_force[1] != 0 || params_.body_force[2] != 0;
    build_bricks();
    if (storage == Storage::whole) {
      allocate(stride_);  // ghosts and solid lanes: finite values, at rest
      for (std::int32_t cell : fluid_slots_) set_equilibrium(cell, params_.rho0, {0, 0, 0});
      force_.resize(stride_);
    } else {
      force_.hold({}, 0);  // nothing held until distribute()
    }
    peak_force_field_bytes_ = force_.bytes();
    build_links();
  }

  void step() override {
    require_populations("step");
    held_velocity_.clear();
    if (steps_ % 2 == 0)
      sweep<true>();
    else
      sweep<false>();
    ++steps_;
  }

  // ---- several ranks (solver.hpp, HaloPlan)
  std::vector<BrickWeight> fluid_bricks() const override {
    std::vector<BrickWeight> out(rows_.size());
    for (std::size_t b = 0; b < rows_.size(); ++b) {
      out[b].first_cell = coordinates(static_cast<std::int32_t>(rows_[b].row[kernels::row_of(0, 0)]));
      out[b].fluid_cells = std::popcount(fluid_lanes_[b]);
    }
    return out;
  }

  std::size_t brick_of(std::int32_t cell) const override {
    return static_cast<std::size_t>(fluid_brick_[cell / kernels::lanes]);
  }

  void state_slots(std::int32_t cell, std::vector<std::uint32_t>& out) const override {
    out.resize(L::q);
    for (int i = 0; i < L::q; ++i) out[i] = static_cast<std::uint32_t>(read_index(cell, i));
  }
  std::span<double> mutable_populations() override { return f_; }
  std::span<const std::int32_t> fluid_slots() const override { return fluid_slots_; }

  // Who reads and writes which population in each phase, simulated over the two-step cycle twice:
  // a population `to` reads in phase q was last written (cyclically) by `from` in phase p; if
  // from != to, `from` sends it after p. Populations no phase writes hold the same value on every
  // rank (the rest state, on every rank and in one process's files alike).
  HaloPlan halo_plan(std::span<const int> owner, int ranks) const override {
    check_owner(owner, ranks);
    return plan_of(owner, ranks, -1);
  }
  HaloPlan halo_plan(std::span<const int> owner, int ranks, int rank) const override {
    check_owner(owner, ranks);
    if (rank < 0 || rank >= ranks)
      throw Error("fluid: halo plan of rank " + std::to_string(rank) + " of " + std::to_string(ranks),
                  "ask for a rank 0 .. ranks - 1");
    return plan_of(owner, ranks, rank);
  }

  // halo_plan() of every rank (only < 0), or the lists from and to `only`: a population only sends
  // was written by it, one it receives is read by it, so both lie in its held bricks, and the last
  // writer needs tracking there alone: the table is a rank's share plus its ghost layer, and of the
  // sweeps only those of the bricks next to a held one are enumerated (a sweep touches its 27).
  HaloPlan plan_of(std::span<const int> owner, int ranks, int only) const {
    HaloPlan plan;
    plan.ranks = ranks;
    for (auto& s : plan.sends) s.assign(static_cast<std::size_t>(ranks) * ranks, {});
    std::vector<std::int32_t> tracked;  // storage number -> its number in the table, -1 untracked
    std::vector<std::uint8_t> near;     // fluid brick -> whether a tracked brick is among its 27
    std::size_t table_stride = stride_;
    if (only >= 0) {
      const std::vector<std::uint32_t> held = held_by(owner, only + 1, only).front();
      tracked.assign(brick_key_.size(), -1);
      for (std::size_t k = 0; k < held.size(); ++k) tracked[held[k]] = static_cast<std::int32_t>(k);
      table_stride = kernels::lanes * held.size();
      near.assign(rows_.size(), 0);
      const int row_b = (axis_ + 1) % 3, row_c = (axis_ + 2) % 3;
      for (std::size_t b = 0; b < rows_.size(); ++b) {
        const std::array<int, 3> p = brick_position(rows_[b].row[kernels::row_of(0, 0)] / kernels::lanes);
        for (int dc = -1; dc <= 1 && !near[b]; ++dc)
          for (int db = -1; db <= 1; ++db)
            for (int da = -1; da <= 1; ++da)
              if (tracked[static_cast<std::size_t>(
                      brick_slot_[brick_key(p[0] + da, wrap_row(p[1] + db, row_b), wrap_row(p[2] + dc, row_c))])] >= 0)
                near[b] = 1;
      }
    }
    constexpr std::int64_t untracked = -1;
    const auto entry = [&](std::uint32_t index) -> std::int64_t {
      if (only < 0) return index;
      const std::size_t i = index / stride_, slot = index % stride_, brick = slot / kernels::lanes;
      if (brick >= tracked.size() || tracked[brick] < 0) return untracked;
      return static_cast<std::int64_t>(i * table_stride + kernels::lanes * static_cast<std::size_t>(tracked[brick]) +
                                       slot % kernels::lanes);
    };
    constexpr std::int32_t unwritten = -1;
    std::vector<std::int32_t> last(L::q * table_stride, unwritten);  // rank * phases + phase of the last write
    for (int pass = 0; pass < 2; ++pass)
      for (int phase = 0; phase < HaloPlan::phases; ++phase) {
        for_each_access(phase, owner, near, [&](int rank, std::uint32_t index, bool write) {
          if (write || pass == 0) return;
          const std::int64_t e = entry(index);
          if (e == untracked) return;
          const std::int32_t w = last[static_cast<std::size_t>(e)];
          if (w == unwritten || w / HaloPlan::phases == rank) return;
          if (only >= 0 && w / HaloPlan::phases != only && rank != only) return;
          plan.sends[w % HaloPlan::phases][static_cast<std::size_t>(w / HaloPlan::phases) * ranks + rank].push_back(index);
        });
        for_each_access(phase, owner, near, [&](int rank, std::uint32_t index, bool write) {
          if (!write) return;
          const std::int64_t e = entry(index);
          if (e != untracked) last[static_cast<std::size_t>(e)] = rank * HaloPlan::phases + phase;
        });
      }
    for (auto& s : plan.sends)
      for (auto& list : s) {
        std::sort(list.begin(), list.end());
        list.erase(std::unique(list.begin(), list.end()), list.end());
      }
    return plan;
  }

  std::vector<std::vector<std::uint32_t>> held_bricks(std::span<const int> owner, int ranks) const override {
    check_owner(owner, ranks);
    return held_by(owner, ranks, -1);
  }

  void distribute(std::span<const int> owner, int rank, HaloExchange* exchange) override {
    check_owner(owner, std::numeric_limits<int>::max());
    if (distributed_) throw Error("fluid: the solver is distributed already", "build a new solver to distribute again");
    hold(held_by(owner, rank + 1, rank).front());
    owner_.assign(owner.begin(), owner.end());
    rank_ = rank;
    owned_bricks_.clear();
    owned_cells_ = 0;
    for (std::size_t b = 0; b < rows_.size(); ++b)
      if (owner[b] == rank) {
        owned_bricks_.push_back(static_cast<std::uint32_t>(b));
        owned_cells_ += static_cast<std::size_t>(std::popcount(fluid_lanes_[b]));
      }
    // The owned bricks' rows, links and outlet cells, in indices of the held populations.
    const auto held = [&](std::uint32_t whole) { return static_cast<std::uint32_t>(stored_index(whole)); };
    owned_rows_.clear();
    owned_moving_begin_.assign(1, 0);
    owned_moving_links_.clear();
    for (std::uint32_t b : owned_bricks_) {
      kernels::BrickRows r = rows_[b];
      for (std::uint32_t& slot : r.row) slot = static_cast<std::uint32_t>(kernels::lanes * held_brick_[slot / kernels::lanes]);
      owned_rows_.push_back(r);
      for (std::uint32_t k = moving_links_begin_[b]; k < moving_links_begin_[b + 1]; ++k)
        owned_moving_links_.push_back({held(moving_links_[k].ghost), held(moving_links_[k].partner), moving_links_[k].delta});
      owned_moving_begin_.push_back(static_cast<std::uint32_t>(owned_moving_links_.size()));
    }
    owned_links_.clear();
    for (std::size_t k = 0; k < links_.size(); ++k)
      if (owner[link_brick_[k]] == rank) owned_links_.push_back({held(links_[k].ghost), held(links_[k].partner)});
    owned_outlets_.clear();
    for (const OutletCell& o : outlet_cells_)
      if (owner[brick_of(o.cell)] == rank) owned_outlets_.push_back(o);
    exchange_ = exchange;
    // Per parity, the owned bricks (numbers k of owned_bricks_) whose sweep writes a population this
    // rank sends after it, then the others: a marker per held population of the sent lists.
    for (int parity = 0; parity < 2; ++parity) {
      std::vector<std::uint32_t>& order = sweep_order_[parity];
      order.clear();
      if (!exchange) continue;
      std::vector<bool> sent(f_.size(), false);
      for (std::uint32_t whole : exchange->sent(3 * parity)) sent[stored_index(whole)] = true;
      std::vector<std::uint32_t> interior;
      for (std::size_t k = 0; k < owned_bricks_.size(); ++k) {
        bool sends = false;
        sweep_access(owned_bricks_[k], parity == 0, [&](std::uint32_t i, bool write) {
          if (write && !sends) sends = sent[stored_index(i)];
        });
        (sends ? order : interior).push_back(static_cast<std::uint32_t>(k));
      }
      boundary_bricks_[parity] = order.size();
      order.insert(order.end(), interior.begin(), interior.end());
    }
  }

  std::size_t stored_index(std::size_t whole) const override {
    if (!distributed_) return whole;
    const std::size_t i = whole / stride_, slot = whole % stride_;
    return i * held_stride_ + kernels::lanes * static_cast<std::size_t>(held_brick_[slot / kernels::lanes]) +
           slot % kernels::lanes;
  }

  void hold_velocity(std::int32_t cell, const std::array<double, 3>& u) override { held_velocity_[cell] = u; }

  void restore_rest(std::int64_t steps_done) override {
    require_populations("restart");
    if (steps_done < 0) throw Error("fluid checkpoint: step count " + std::to_string(steps_done), "restart from an intact checkpoint");
    const std::size_t n = f_.size() / L::q;
    for (int i = 0; i < L::q; ++i) std::fill(f_.begin() + i * n, f_.begin() + (i + 1) * n, L::w[i] * params_.rho0);
    steps_ = steps_done;
    held_velocity_.clear();
  }

  std::size_t restore_cells(std::span<const std::int64_t> cells, std::span<const double> states) override {
    require_populations("restart");
    if (states.size() != L::q * cells.size())
      throw Error("fluid checkpoint: " + std::to_string(states.size()) + " state values for " +
                      std::to_string(cells.size()) + " cells of " + std::to_string(L::q) + " populations",
                  "restart with the lattice the checkpoint was written with");
    std::size_t taken = 0;
    for (std::size_t k = 0; k < cells.size(); ++k) {
      if (cells[k] < 0 || static_cast<std::size_t>(cells[k]) >= fluid_slots_.size())
        throw Error("fluid checkpoint: cell " + std::to_string(cells[k]) + " outside the " +
                        std::to_string(fluid_slots_.size()) + " fluid cells",
                    "restart from an intact checkpoint of this scene");
      const std::int32_t cell = fluid_slots_[static_cast<std::size_t>(cells[k])];
      if (!owns(cell)) continue;
      for (int i = 0; i < L::q; ++i) f_[read_at(cell, i)] = states[L::q * k + i];
      ++taken;
    }
    return taken;
  }

  // Held bricks keep the storage order, so a piece of the whole storage spanning held bricks
  // b0 .. b1 of one direction holds each of them at the same offset as its brick number from b0.
  void restore_pieces(std::int64_t steps_done, const ReadPopulations& read, std::size_t piece) override {
    require_populations("restart");
    if (steps_done < 0) throw Error("fluid checkpoint: step count " + std::to_string(steps_done), "restart from an intact checkpoint");
    piece = std::max<std::size_t>(piece, kernels::lanes);
    if (!distributed_) {
      for (std::size_t at = 0; at < f_.size(); at += piece)
        read(at, std::span<double>(f_.data() + at, std::min(piece, f_.size() - at)));
    } else {
      std::vector<std::uint32_t> held;
      for (std::size_t b = 0; b < held_brick_.size(); ++b)
        if (held_brick_[b] >= 0) held.push_back(static_cast<std::uint32_t>(b));
      std::vector<double> buffer;
      const std::size_t span = piece / kernels::lanes;  // bricks a piece spans
      for (int i = 0; i < L::q; ++i)
        for (std::size_t k0 = 0; k0 < held.size();) {
          std::size_t k1 = k0 + 1;
          while (k1 < held.size() && held[k1] < held[k0] + span) ++k1;
          buffer.resize(kernels::lanes * (held[k1 - 1] - held[k0] + 1));
          read(i * stride_ + kernels::lanes * held[k0], buffer);
          for (std::size_t k = k0; k < k1; ++k)
            std::copy_n(buffer.begin() + kernels::lanes * (held[k] - held[k0]), kernels::lanes,
                        f_.begin() + i * held_stride_ + kernels::lanes * k);
          k0 = k1;
        }
    }
    steps_ = steps_done;
    held_velocity_.clear();
  }

  std::int64_t steps_done() const override { return steps_; }
  const Geometry& geometry() const override { return geo_; }
  const FluidParams& params() const override { return params_; }
  std::size_t fluid_cells() const override { return fluid_slots_.size(); }
  const std::int32_t* fluid_index() const override { return dense_to_slot_.data(); }
  std::array<int, 3> coordinates(std::int32_t cell) const override {
    const std::array<int, 3> b = brick_position(static_cast<std::size_t>(cell) / kernels::lanes);
    std::array<int, 3> p;
    p[axis_] = kernels::lanes * b[0] + cell % kernels::lanes;
    p[(axis_ + 1) % 3] = b[1];
    p[(axis_ + 2) % 3] = b[2];
    return p;
  }
  ForceField& force_field() override { return force_; }

  std::array<double, 3> velocity(std::int32_t cell) const override {
    if (!owns(cell)) {
      const auto held = held_velocity_.find(cell);
      if (held == held_velocity_.end()) not_here(cell, "velocity");
      return held->second;
    }
    const kernels::Moments m = cell_moments(cell);
    return {m.u[0], m.u[1], m.u[2]};
  }
  double density(std::int32_t cell) const override {
    if (!owns(cell)) not_here(cell, "density");
    return cell_moments(cell).rho;
  }
  void moments(std::span<const std::int32_t> cells, double* out) const override {
    for (std::int32_t cell : cells)
      if (!owns(cell)) not_here(cell, "moments");
#pragma omp parallel for schedule(static) if (cells.size() >= parallel_threshold)
    for (std::size_t k = 0; k < cells.size(); ++k) {
      const kernels::Moments m = cell_moments(cells[k]);
      double* o = out + 4 * k;
      o[0] = m.u[0];
      o[1] = m.u[1];
      o[2] = m.u[2];
      o[3] = m.rho;
    }
  }

  void set_equilibrium(std::int32_t cell, double rho, const std::array<double, 3>& u) override {
    require_populations("equilibrium");
    if (!owns(cell)) not_here(cell, "equilibrium");
    for (int i = 0; i < L::q; ++i) f_[read_at(cell, i)] = kernels::equilibrium<L>(i, rho, u.data());
  }

  void change_relaxation(double tau) override {
    if (!(tau > 0.5)) throw Error("fluid: relaxation time tau = " + num(tau) + " must exceed 1/2", "choose tau > 0.5");
    require_populations("relaxation change");
    FluidParams next = params_;
    next.tau = tau;
    const auto odd_tau = [&](const FluidParams& p) {
      return p.collision == Collision::TRT ? p.magic / (p.tau - 0.5) + 0.5 : p.tau;
    };
    const double nu_ratio = (tau - 0.5) / (params_.tau - 0.5);
    const double even = tau / params_.tau;
    const double odd = odd_tau(next) / odd_tau(params_) * nu_ratio;
#pragma omp parallel for schedule(static) if (fluid_cells() >= parallel_threshold)
    for (std::size_t k = 0; k < fluid_slots_.size(); ++k) {
      const std::int32_t cell = fluid_slots_[k];
      if (!owns(cell)) continue;
      double f[L::q], neq[L::q], g[3];
      for (int i = 0; i < L::q; ++i) f[i] = f_[read_at(cell, i)];
      const kernels::Moments m = kernels::moments<L>(f, cell_force(cell, g));
      for (int i = 0; i < L::q; ++i) neq[i] = f[i] - kernels::equilibrium<L>(i, m.rho, m.u);
      const double rho = params_.rho0 + (m.rho - params_.rho0) * nu_ratio;
      for (int i = 0; i < L::q; ++i) {
        const double n_even = 0.5 * (neq[i] + neq[L::opposite[i]]), n_odd = 0.5 * (neq[i] - neq[L::opposite[i]]);
        f_[read_at(cell, i)] = kernels::equilibrium<L>(i, rho, m.u) + even * n_even + odd * n_odd;
      }
    }
    params_ = next;
    relax_ = kernels::relaxation(params_.tau, params_.magic);
  }

  std::vector<double> velocity_field() const override {
    std::vector<double> u(3 * geo_.cell_count(), 0.0);
#pragma omp parallel for schedule(static) if (fluid_cells() >= parallel_threshold)
    for (std::size_t k = 0; k < fluid_slots_.size(); ++k) {
      if (!owns(fluid_slots_[k])) continue;
      const kernels::Moments m = cell_moments(fluid_slots_[k]);
      double* out = &u[3 * dense_index(fluid_slots_[k])];
      out[0] = m.u[0];
      out[1] = m.u[1];
      out[2] = m.u[2];
    }
    return u;
  }

  std::vector<double> density_field() const override {
    std::vector<double> rho(geo_.cell_count(), 0.0);
#pragma omp parallel for schedule(static) if (fluid_cells() >= parallel_threshold)
    for (std::size_t k = 0; k < fluid_slots_.size(); ++k)
      if (owns(fluid_slots_[k])) rho[dense_index(fluid_slots_[k])] = cell_moments(fluid_slots_[k]).rho;
    return rho;
  }

  // The populations the next step reads, of the fluid cells only (ghost slots hold copies); on
  // a distributed solver of the cells it owns (so is flow_rate()).
  double total_mass() const override {
    double mass = 0;
#pragma omp parallel for reduction(+ : mass) schedule(static) if (fluid_cells() >= parallel_threshold)
    for (std::size_t k = 0; k < fluid_slots_.size(); ++k)
      if (owns(fluid_slots_[k]))
        for (int i = 0; i < L::q; ++i) mass += f_[read_at(fluid_slots_[k], i)];
    return mass;
  }

  double flow_rate(int x) const override {
    if (x < 0 || x >= geo_.nx)
      throw Error("fluid: flow rate asked at plane x = " + std::to_string(x) + " outside 0.." +
                      std::to_string(geo_.nx - 1),
                  "ask for a plane inside the box");
    double q = 0;
    for (int z = 0; z < geo_.nz; ++z)
      for (int y = 0; y < geo_.ny; ++y) {
        const std::int32_t cell = dense_to_slot_[geo_.index(x, y, z)];
        if (cell >= 0 && owns(cell)) {
          const kernels::Moments m = cell_moments(cell);
          q += m.rho * m.u[0];
        }
      }
    return q / params_.rho0;
  }

  std::optional<Instability> check_stability() const override { return instability(worst_cell()); }

  // The worst cell: the first non-finite one, else the largest Mach number (index order, so
  // that every thread count and rank count names the same cell).
  WorstCell worst_cell() const override {
    WorstCell worst;
#pragma omp declare reduction(worse : WorstCell : omp_out = WorstCell::worse(omp_out, omp_in)) \
    initializer(omp_priv = WorstCell{})
#pragma omp parallel for reduction(worse : worst) schedule(static) if (fluid_cells() >= parallel_threshold)
    for (std::size_t k = 0; k < fluid_slots_.size(); ++k) {
      if (!owns(fluid_slots_[k])) continue;
      const kernels::Moments m = cell_moments(fluid_slots_[k]);
      const double mach = std::sqrt(m.u[0] * m.u[0] + m.u[1] * m.u[1] + m.u[2] * m.u[2]) / cs;
      worst = WorstCell::worse(worst, WorstCell{mach, k, !std::isfinite(m.rho) || !std::isfinite(mach)});
    }
    return worst;
  }

  std::optional<Instability> instability(const WorstCell& worst) const override {
    if (!worst.not_finite && !(worst.mach > params_.mach_limit)) return std::nullopt;
    Instability s;
    s.step = steps_;
    s.cell = coordinates(fluid_slots_[worst.index]);
    s.value = worst.not_finite ? std::numeric_limits<double>::quiet_NaN() : worst.mach;
    s.cause = worst.not_finite ? "density or velocity is NaN"
                               : "local Mach number " + num(worst.mach) + " > limit " + num(params_.mach_limit);
    s.fix = "lower the inlet velocity or the driving force, refine the grid (smaller dx), or raise tau "
            "(now " + num(params_.tau) + ")";
    return s;
  }

  std::span<const double> populations() const override { return f_; }

  StorageReport storage() const override {
    StorageReport r;
    r.brick_axis = axis_;
    r.fluid_cells = fluid_slots_.size();
    r.fluid_bricks = rows_.size();
    r.ghost_bricks = brick_key_.size() - rows_.size();
    r.fluid_lanes = kernels::lanes * rows_.size();
    r.scalar_links = links_.size();
    r.moving_links = moving_links_.size();
    for (std::uint8_t m : bounce_) r.bounce_links += static_cast<std::size_t>(std::popcount(m));
    r.wall_bricks = bounce_.size() / L::q;
    r.outlet_cells = outlet_cells_.size();
    r.held_bricks = distributed_ ? held_bricks_ : brick_key_.size();
    r.population_bytes = f_.size() * sizeof(double);
    r.population_stride = distributed_ ? held_stride_ : stride_;
    r.peak_population_bytes = peak_population_bytes_;
    r.stored_populations = L::q * stride_;
    r.peak_force_field_bytes = peak_force_field_bytes_;
    r.owned_bricks = distributed_ ? owned_bricks_.size() : rows_.size();
    r.boundary_bricks = boundary_bricks_;
    return r;
  }

  // The whole storage's populations (a checkpoint; populations() itself before distribute(), to
  // set the step count); a distributed solver keeps its held bricks'.
  void restore(std::span<const double> populations, std::int64_t steps_done) override {
    require_populations("restart");
    if (populations.size() != L::q * stride_ || steps_done < 0)
      throw Error("fluid checkpoint: " + std::to_string(populations.size()) + " populations at step " +
                      std::to_string(steps_done) + " for a solver storing " + std::to_string(L::q * stride_),
                  "restart with the geometry and lattice the checkpoint was written with");
    if (!distributed_) {
      if (populations.data() != f_.data()) std::copy(populations.begin(), populations.end(), f_.begin());
    } else {
      for (std::size_t brick = 0; brick < held_brick_.size(); ++brick)
        if (held_brick_[brick] >= 0)
          for (int i = 0; i < L::q; ++i)
            std::copy_n(populations.begin() + i * stride_ + kernels::lanes * brick, kernels::lanes,
                        f_.begin() + i * held_stride_ + kernels::lanes * held_brick_[brick]);
    }
    steps_ = steps_done;
    held_velocity_.clear();
  }

 private:
  bool owns(std::int32_t cell) const { return !distributed_ || owner_[brick_of(cell)] == rank_; }
  void require_populations(const char* what) const {
    if (f_.empty())
      throw Error(std::string("fluid: ") + what + " on a solver built without populations (Storage::deferred)",
                  "distribute() it first: that allocates the populations of its held bricks");
  }
  // The populations: `stride` slots a direction, every one at rest (the equilibrium of rho0, u = 0).
  void allocate(std::size_t stride) {
    decltype(f_)().swap(f_);  // the old array goes first: the new one never comes on top of it
    f_.resize(L::q * stride);
    for (int i = 0; i < L::q; ++i)
      std::fill(f_.begin() + i * stride, f_.begin() + (i + 1) * stride, L::w[i] * params_.rho0);
    peak_population_bytes_ = std::max(peak_population_bytes_, f_.size() * sizeof(double));
  }
  [[noreturn]] void not_here(std::int32_t cell, const char* what) const {
    const std::array<int, 3> p = coordinates(cell);
    throw Error("fluid rank " + std::to_string(rank_) + ": the " + what + " of cell (" + std::to_string(p[0]) + ", " +
                    std::to_string(p[1]) + ", " + std::to_string(p[2]) + "), which rank " +
                    std::to_string(owner_[brick_of(cell)]) + " owns",
                "ask the owner (FluidRanks::gather) before reading a cell on another rank");
  }

  // held_bricks() of the ranks 0 .. ranks - 1, or of `only` alone (only >= 0: one list).
  std::vector<std::vector<std::uint32_t>> held_by(std::span<const int> owner, int ranks, int only) const {
    const std::size_t bricks = brick_key_.size();
    const int first = only < 0 ? 0 : only, count = only < 0 ? ranks : 1;
    std::vector<bool> mark(bricks * static_cast<std::size_t>(count), false);
    const auto keep = [&](int r, std::size_t brick) {
      if (r >= first && r < first + count) mark[static_cast<std::size_t>(r - first) * bricks + brick] = true;
    };
    const int row_b = (axis_ + 1) % 3, row_c = (axis_ + 2) % 3;
    for (std::size_t brick = 0; brick < bricks; ++brick) {
      if (fluid_brick_[brick] < 0) continue;
      const int r = owner[static_cast<std::size_t>(fluid_brick_[brick])];
      if (r < first || r >= first + count) continue;
      const std::array<int, 3> p = brick_position(brick);
      for (int dc = -1; dc <= 1; ++dc)
        for (int db = -1; db <= 1; ++db)
          for (int da = -1; da <= 1; ++da)
            keep(r, static_cast<std::size_t>(
                        brick_slot_[brick_key(p[0] + da, wrap_row(p[1] + db, row_b), wrap_row(p[2] + dc, row_c))]));
    }
    // A sweep reads and writes only in the 27 bricks around the swept one (kept above): the link
    // and outlet phases alone reach farther.
    for (int phase = 0; phase < HaloPlan::phases; ++phase)
      if (phase % 3 != 0)
        for_each_access(phase, owner, {}, [&](int r, std::uint32_t index, bool) { keep(r, index % stride_ / kernels::lanes); });
    std::vector<std::vector<std::uint32_t>> held(static_cast<std::size_t>(count));
    for (int k = 0; k < count; ++k)
      for (std::size_t brick = 0; brick < bricks; ++brick)
        if (mark[static_cast<std::size_t>(k) * bricks + brick]) held[k].push_back(static_cast<std::uint32_t>(brick));
    return held;
  }

  // From now on only `held` bricks' populations (storage numbers, ascending): in that order, so
  // that the bricks of a row, consecutive in the whole storage, stay consecutive (the sweep's
  // shifted loads read the next brick of the row).
  // A solver built with Storage::deferred has no populations yet: its held bricks' start at rest.
  void hold(const std::vector<std::uint32_t>& held) {
    held_brick_.assign(brick_key_.size(), -1);
    for (std::size_t k = 0; k < held.size(); ++k) held_brick_[held[k]] = static_cast<std::int32_t>(k);
    held_bricks_ = held.size();
    held_stride_ = held_stride(kernels::lanes * held.size());
    if (f_.empty()) {
      allocate(held_stride_);
    } else {
      std::vector<double, HugePageAllocator<double>> f(L::q * held_stride_);
      for (int i = 0; i < L::q; ++i) {
        std::fill(f.begin() + i * held_stride_, f.begin() + (i + 1) * held_stride_, L::w[i] * params_.rho0);
        for (std::size_t k = 0; k < held.size(); ++k)
          std::copy_n(f_.begin() + i * stride_ + kernels::lanes * held[k], kernels::lanes,
                      f.begin() + i * held_stride_ + kernels::lanes * k);
      }
      f_ = std::move(f);
    }
    // The force field in the same held numbering (ForceField::hold), what was spread kept.
    ForceField spread = std::move(force_);
    force_ = ForceField{};
    force_.hold(held_brick_, held.size());
    for (std::int32_t cell : spread.touched) {
      const std::size_t i = static_cast<std::size_t>(spread.index(cell));
      force_.add(cell, spread.g[3 * i], spread.g[3 * i + 1], spread.g[3 * i + 2]);
    }
    peak_force_field_bytes_ = std::max(peak_force_field_bytes_, force_.bytes());
    distributed_ = true;
  }

  // The stride of `slots` held populations a direction: padded as build_bricks() pads stride_,
  // then on to the next stride equal to one process's modulo 2 MiB (the huge page) where that adds
  // at most 1/8: the Q arrays then lie relative to each other as one process's do. Some strides
  // make the sweep of the same cells 10-20 % slower (measured, cause not resolved: docs/fluid.md,
  // "Layout of a rank's arrays"); a rank then sweeps as fast as one process's layout does.
  std::size_t held_stride(std::size_t slots) const {
    constexpr std::size_t page = (std::size_t{2} << 20) / sizeof(double);
    const std::size_t least = slots + 16, same = least + (stride_ % page + page - least % page) % page;
    return same - least <= least / 8 ? same : least;
  }

  void check_owner(std::span<const int> owner, int ranks) const {
    if (owner.size() != rows_.size())
      throw Error("fluid decomposition: " + std::to_string(owner.size()) + " owners for " +
                      std::to_string(rows_.size()) + " fluid bricks",
                  "decompose the solver's own fluid_bricks()");
    for (int r : owner)
      if (r < 0 || r >= ranks)
        throw Error("fluid decomposition: owner rank " + std::to_string(r) + " outside 0 .. " + std::to_string(ranks - 1),
                    "decompose for the number of ranks the fluid runs on");
  }

  // visit(population index, write) for what the sweep of fluid brick b reads and writes (phase 0
  // if even, else 3; for_each_access).
  template <class Visit>
  void sweep_access(std::size_t b, bool even, Visit&& visit) const {
    const auto index = [](std::size_t v) { return static_cast<std::uint32_t>(v); };
    const kernels::BrickRows& rows = rows_[b];
    const std::size_t own = rows.row[kernels::row_of(0, 0)];
    const std::uint8_t* walls = bounce_of_[b] == no_walls ? nullptr : &bounce_[bounce_of_[b]];
    for (int l = 0; l < kernels::lanes; ++l) {
      if (!(fluid_lanes_[b] >> l & 1)) continue;
      const auto cell = static_cast<std::int32_t>(own + l);
      for (int i = 0; i < L::q; ++i) {
        visit(index(read_index(cell, i, even)), false);
        const int ca = L::c[i][axis_], cb = L::c[i][(axis_ + 1) % 3], cc = L::c[i][(axis_ + 2) % 3];
        if (even || (walls && (walls[i] >> l & 1)))
          visit(index(L::opposite[i] * stride_ + own + l), true);
        else
          visit(index(i * stride_ + rows.row[kernels::row_of(cb, cc)] + l + ca), true);
      }
    }
    for (std::uint32_t k = moving_links_begin_[b]; k < moving_links_begin_[b + 1]; ++k)
      visit(even ? moving_links_[k].ghost : moving_links_[k].partner, true);
  }

  // visit(rank, population index, write) for every population a phase (HaloPlan) reads and
  // writes, with the rank that does it: the owner of the brick, of the link's cell, of the outlet
  // cell. The sweep reads and writes exactly what collide_stream_brick does for the fluid lanes
  // (lbm_sweep.hpp; the other lanes are loaded but never stored). The links with a delta read what
  // their own brick wrote in the same phase: only their writes are listed.
  // sweep_only: the fluid bricks whose sweep is visited (all if empty; the sweep of a brick
  // touches only the 27 bricks around it).
  template <class Visit>
  void for_each_access(int phase, std::span<const int> owner, std::span<const std::uint8_t> sweep_only,
                       Visit&& visit) const {
    const bool even = phase < 3;
    const auto index = [](std::size_t v) { return static_cast<std::uint32_t>(v); };
    if (phase % 3 == 0) {
      for (std::size_t b = 0; b < rows_.size(); ++b) {
        if (!sweep_only.empty() && !sweep_only[b]) continue;
        const int r = owner[b];
        sweep_access(b, even, [&](std::uint32_t i, bool write) { visit(r, i, write); });
      }
    } else if (phase % 3 == 1) {
      for (std::size_t k = 0; k < links_.size(); ++k) {
        const int r = owner[link_brick_[k]];
        visit(r, even ? links_[k].partner : links_[k].ghost, false);
        visit(r, even ? links_[k].ghost : links_[k].partner, true);
      }
    } else {
      for (const OutletCell& o : outlet_cells_) {
        const int r = owner[brick_of(o.cell)];
        for (int i = 0; i < L::q; ++i) visit(r, index(read_index(o.donor, i, !even)), false);
        for (int i = 0; i < L::q; ++i)
          if (L::c[i][0] < 0) visit(r, index(read_index(o.cell, i, !even)), true);
      }
    }
  }

  // Brick (ba, b, c) of the grid of bricks around the box: ba = -1 .. nba along the brick axis,
  // b and c = -1 .. n along the two other axes (A + 1, A + 2 mod 3).
  std::size_t brick_key(int ba, int b, int c) const {
    return static_cast<std::size_t>(ba + 1) +
           brick_dims_[0] * (static_cast<std::size_t>(b + 1) + brick_dims_[1] * static_cast<std::size_t>(c + 1));
  }
  std::array<int, 3> brick_position(std::size_t brick) const {
    const std::size_t key = brick_key_[brick];
    return {static_cast<int>(key % brick_dims_[0]) - 1, static_cast<int>(key / brick_dims_[0] % brick_dims_[1]) - 1,
            static_cast<int>(key / (brick_dims_[0] * brick_dims_[1])) - 1};
  }
  // The slot of the cell at p (one cell beyond the box at most, wrapped across periodic faces of
  // the row axes), which is next to a fluid brick.
  std::size_t slot_at(const std::array<int, 3>& p) const {
    const int a = p[axis_], ba = a >= 0 ? a / kernels::lanes : -1;
    return static_cast<std::size_t>(kernels::lanes) *
               brick_slot_[brick_key(ba, wrap_row(p[(axis_ + 1) % 3], (axis_ + 1) % 3),
                                     wrap_row(p[(axis_ + 2) % 3], (axis_ + 2) % 3))] +
           static_cast<std::size_t>(a - kernels::lanes * ba);
  }
  // A row coordinate v along axis `axis` other than the brick axis, wrapped if that axis is periodic.
  int wrap_row(int v, int axis) const {
    const int n = size(axis);
    if (geo_.faces[2 * axis].kind != BoundaryKind::Periodic || (v >= 0 && v < n)) return v;
    return (v + n) % n;
  }
  int size(int axis) const { return axis == 0 ? geo_.nx : axis == 1 ? geo_.ny : geo_.nz; }
  std::size_t dense_index(std::int32_t cell) const {
    const std::array<int, 3> p = coordinates(cell);
    return geo_.index(p[0], p[1], p[2]);
  }

  // Storage index of the population f_i that the next step reads for the fluid cell `cell`.
  std::size_t read_index(std::int32_t cell, int i) const { return read_index(cell, i, steps_ % 2 == 0); }
  // The same for the step of the given parity.
  std::size_t read_index(std::int32_t cell, int i, bool even) const {
    const StoredSlot s = read_slot(cell, i, even);
    return s.direction * stride_ + s.slot;
  }
  // stored_index(read_index(cell, i)) without its divisions (the output's and the outlet's
  // reads of a distributed solver: docs/fluid.md, "Output on several ranks").
  std::size_t read_at(std::int32_t cell, int i) const { return read_at(cell, i, steps_ % 2 == 0); }
  std::size_t read_at(std::int32_t cell, int i, bool even) const {
    const StoredSlot s = read_slot(cell, i, even);
    if (!distributed_) return s.direction * stride_ + s.slot;
    return s.direction * held_stride_ + kernels::lanes * static_cast<std::size_t>(held_brick_[s.slot / kernels::lanes]) +
           s.slot % kernels::lanes;
  }
  // Where read_index() points: the direction's array and the slot in it.
  struct StoredSlot {
    std::size_t direction, slot;
  };
  StoredSlot read_slot(std::int32_t cell, int i, bool even) const {
    const std::size_t here{static_cast<std::size_t>(cell)};
    if (even) return {static_cast<std::size_t>(i), here};
    const std::int32_t brick = fluid_brick_[cell / kernels::lanes];
    // A wall behind the cell: f_i is where the even step left f*_opp(i) (lbm_sweep.hpp).
    if (bounce_of_[brick] != no_walls && (bounce_[bounce_of_[brick] + L::opposite[i]] >> (cell % kernels::lanes) & 1))
      return {static_cast<std::size_t>(i), here};
    const kernels::BrickRows& b = rows_[brick];
    const int a = axis_, ca = L::c[i][a], cb = L::c[i][(a + 1) % 3], cc = L::c[i][(a + 2) % 3];
    return {static_cast<std::size_t>(L::opposite[i]),
            static_cast<std::size_t>(b.row[kernels::row_of(-cb, -cc)] + cell % kernels::lanes - ca)};
  }

  // Body force plus the immersed-boundary force of a cell, or nullptr where both are zero. On a
  // distributed solver only of a cell it holds (every caller reads owned cells).
  const double* cell_force(std::int32_t cell, double* g) const {
    const std::int64_t x = force_.index(cell);
    const bool touched = x >= 0 && force_.is_touched[static_cast<std::size_t>(x)] != 0;
    if (!touched && !has_body_force_) return nullptr;
    g[0] = params_.body_force[0];
    g[1] = params_.body_force[1];
    g[2] = params_.body_force[2];
    if (touched) {
      const double* in = &force_.g[3 * static_cast<std::size_t>(x)];
      g[0] += in[0];
      g[1] += in[1];
      g[2] += in[2];
    }
    return g;
  }

  // After the step: f_k(x) = f_k(d) + f_eq_k(rho0, u_d) - f_eq_k(rho_d, u_d) for each k entering
  // from beyond XMax. The slots of x written here are read by x alone in the next step, whose
  // parity is NextEven.
  template <bool NextEven>
  void apply_outlet(const OutletCell& o) {
    double fd[L::q];
    for (int i = 0; i < L::q; ++i) fd[i] = f_[read_at(o.donor, i, NextEven)];
    const kernels::Moments m = kernels::moments<L>(fd, nullptr);
    for (int i = 0; i < L::q; ++i)
      if (L::c[i][0] < 0)
        f_[read_at(o.cell, i, NextEven)] =
            fd[i] + (params_.rho0 - m.rho) / m.rho * kernels::equilibrium<L>(i, m.rho, m.u);
  }

  kernels::Moments cell_moments(std::int32_t cell) const {
    require_populations("moments");
    double f[L::q], g[3];
    for (int i = 0; i < L::q; ++i) f[i] = f_[read_at(cell, i)];
    return kernels::moments<L>(f, cell_force(cell, g));
  }

  // One collide-and-stream sweep over the fluid bricks (the hot loop) through the SIMD kernels
  // of lbm_sweep.hpp, each brick with or without forcing as a whole, then the link copies.
  template <bool Even>
  void sweep() {
    if (params_.collision == Collision::BGK)
      sweep<Even, Collision::BGK>();
    else
      sweep<Even, Collision::TRT>();
  }
  template <bool Even, Collision C>
  void sweep() {
    if (axis_ == 0)
      sweep<Even, C, 0>();
    else if (axis_ == 1)
      sweep<Even, C, 1>();
    else
      sweep<Even, C, 2>();
  }

  // What every brick of a sweep shares.
  struct SweepContext {
    kernels::Sweep s;
    const std::uint8_t* touched;
    kernels::BlockForce force;
    kernels::Forcing untouched;
    double* f;
    const std::uint8_t* bounce;
  };
  SweepContext sweep_context() {
    return {{f_.data(), distributed_ ? held_stride_ : stride_},
            force_.is_touched.data(),
            {force_.g.data(), {params_.body_force[0], params_.body_force[1], params_.body_force[2]}},
            has_body_force_ ? kernels::Forcing::Uniform : kernels::Forcing::None,
            f_.data(),
            bounce_.data()};
  }

  // One fluid brick b, with its bounce-back links: `rows` in the slots of x.f (rows_[b], or its
  // held slots on a distributed solver), the moving links [moving, moving_end) in its indices.
  template <bool Even, Collision C, int A>
  [[gnu::always_inline]] inline void sweep_brick(const SweepContext& x, std::size_t b, const kernels::BrickRows& rows,
                                                 const MovingLink* moving, const MovingLink* moving_end) {
    using kernels::Forcing;
    // Lane 0's index in the force field: its slot in x.f, the cell id on one process, the held
    // slot on a distributed solver, whose force field is numbered as its populations (ForceField::hold).
    const std::size_t cell = rows.row[kernels::row_of(0, 0)];
    std::uint64_t any_touched;  // the lanes flags of the brick at once
    static_assert(kernels::lanes == sizeof any_touched);
    std::memcpy(&any_touched, x.touched + cell, sizeof any_touched);
    const std::uint8_t* const walls = Even || bounce_of_[b] == no_walls ? nullptr : x.bounce + bounce_of_[b];
    switch (any_touched != 0 ? Forcing::Field : x.untouched) {
      case Forcing::None:
        kernels::collide_stream_brick<L, C, Forcing::None, Even, A>(x.s, rows, fluid_lanes_[b], relax_, x.force, walls);
        break;
      case Forcing::Uniform:
        kernels::collide_stream_brick<L, C, Forcing::Uniform, Even, A>(x.s, rows, fluid_lanes_[b], relax_, x.force,
                                                                       walls);
        break;
      case Forcing::Field: {
        const kernels::BlockForce here{x.force.field + 3 * cell, {x.force.body[0], x.force.body[1], x.force.body[2]}};
        kernels::collide_stream_brick<L, C, Forcing::Field, Even, A>(x.s, rows, fluid_lanes_[b], relax_, here, walls);
        break;
      }
    }
    double* const f = x.f;
    for (; moving != moving_end; ++moving) {
      const MovingLink& l = *moving;
      if constexpr (Even)
        f[l.ghost] = f[l.partner] + l.delta;
      else
        f[l.partner] = f[l.ghost] + l.delta;
    }
  }

  template <bool Even>
  static void copy_link(double* f, const Link& l) {
    if constexpr (Even)
      f[l.ghost] = f[l.partner];
    else
      f[l.partner] = f[l.ghost];
  }

  template <bool Even, Collision C, int A>
  void sweep() {
    if (distributed_) return sweep_distributed<Even, C, A>();
    const SweepContext x = sweep_context();
    const std::size_t bricks = rows_.size();
    double* const f = f_.data();
    const std::size_t periodic = links_.size(), outlets = outlet_cells_.size();
    // One parallel region per step: the bricks, each with its bounce-back links; then, after a
    // barrier, the periodic links and the outlet, which read slots of other bricks.
#pragma omp parallel if (fluid_cells() >= parallel_threshold)
    {
#pragma omp for schedule(static) nowait
      for (std::size_t b = 0; b < bricks; ++b)
        sweep_brick<Even, C, A>(x, b, rows_[b], moving_links_.data() + moving_links_begin_[b],
                                moving_links_.data() + moving_links_begin_[b + 1]);
      if (periodic + outlets > 0) {
#pragma omp barrier
        if (periodic > 0) {
#pragma omp for schedule(static)
          for (std::size_t k = 0; k < periodic; ++k) copy_link<Even>(f, links_[k]);
        }
        // After the copies (it overwrites what links through the box's XMax edges left), with
        // the populations the next step reads: those of the other parity.
#pragma omp for schedule(static) nowait
        for (std::size_t k = 0; k < outlets; ++k) apply_outlet<!Even>(outlet_cells_[k]);
      }
    }
  }

  // The same on several ranks: this rank's bricks, links and outlet cells, the halo exchange
  // after each phase (HaloPlan; phase 3 * parity + 0, 1, 2).
  template <bool Even, Collision C, int A>
  void sweep_distributed() {
    const SweepContext x = sweep_context();
    const std::size_t bricks = owned_bricks_.size();
    const bool parallel = owned_cells_ >= parallel_threshold;
    const int phase = Even ? 0 : 3;
    const auto brick = [&](std::size_t k) {
      sweep_brick<Even, C, A>(x, owned_bricks_[k], owned_rows_[k], owned_moving_links_.data() + owned_moving_begin_[k],
                              owned_moving_links_.data() + owned_moving_begin_[k + 1]);
    };
    if (exchange_ && exchange_->overlap) {
      const std::uint32_t* order = sweep_order_[Even ? 0 : 1].data();
      const std::size_t boundary = boundary_bricks_[Even ? 0 : 1], every = exchange_->progress_every;
#pragma omp parallel for schedule(static) if (parallel)
      for (std::size_t k = 0; k < boundary; ++k) brick(order[k]);
      exchange_->start(phase, f_.data());
#pragma omp parallel if (parallel)
      {
        const bool master = omp_thread() == 0;
        std::size_t done = 0;
#pragma omp for schedule(static) nowait
        for (std::size_t k = boundary; k < bricks; ++k) {
          brick(order[k]);
          if (every > 0 && master && ++done % every == 0) exchange_->progress();
        }
      }
      exchange_->finish(phase, f_.data());
    } else {
#pragma omp parallel for schedule(static) if (parallel)
      for (std::size_t k = 0; k < bricks; ++k) brick(k);
      if (exchange_) exchange_->exchange(phase, f_.data());
    }
#pragma omp parallel for schedule(static) if (parallel)
    for (std::size_t k = 0; k < owned_links_.size(); ++k) copy_link<Even>(x.f, owned_links_[k]);
    if (exchange_) exchange_->exchange(phase + 1, f_.data());
#pragma omp parallel for schedule(static) if (parallel)
    for (std::size_t k = 0; k < owned_outlets_.size(); ++k) apply_outlet<!Even>(owned_outlets_[k]);
    if (exchange_) exchange_->exchange(phase + 2, f_.data());
  }

  // Fluid bricks and stored bricks for bricks along axis `axis`: lanes_of[key] has bit l set for
  // each fluid lane, stored[key] for every brick the sweep touches. Sets axis_ and brick_dims_
  // to the plan's (brick_key and wrap_row read them); build_bricks() keeps the chosen plan's.
  struct BrickPlan {
    int axis;
    std::array<std::size_t, 3> dims;
    std::vector<std::uint8_t> lanes_of, stored;
    std::size_t stored_count = 0;
  };
  BrickPlan plan_bricks(int axis) {
    axis_ = axis;
    const int na = size(axis), nb = size((axis + 1) % 3), nc = size((axis + 2) % 3);
    const int nba = (na + kernels::lanes - 1) / kernels::lanes;
    BrickPlan plan;
    plan.axis = axis;
    brick_dims_ = plan.dims = {static_cast<std::size_t>(nba) + 2, static_cast<std::size_t>(nb) + 2,
                               static_cast<std::size_t>(nc) + 2};
    const std::size_t keys = plan.dims[0] * plan.dims[1] * plan.dims[2];
    plan.lanes_of.assign(keys, 0);
    plan.stored.assign(keys, 0);
    for (int z = 0; z < geo_.nz; ++z)
      for (int y = 0; y < geo_.ny; ++y)
        for (int x = 0; x < geo_.nx; ++x)
          if (!geo_.is_solid(x, y, z)) {
            const int p[3] = {x, y, z};
            const int a = p[axis];
            plan.lanes_of[brick_key(a / kernels::lanes, p[(axis + 1) % 3], p[(axis + 2) % 3])] |=
                static_cast<std::uint8_t>(1u << (a % kernels::lanes));
          }
    for (int c = 0; c < nc; ++c)
      for (int b = 0; b < nb; ++b)
        for (int ba = 0; ba < nba; ++ba)
          if (plan.lanes_of[brick_key(ba, b, c)])
            for (int dc = -1; dc <= 1; ++dc)
              for (int db = -1; db <= 1; ++db)
                for (int da = -1; da <= 1; ++da) {
                  std::uint8_t& s = plan.stored[brick_key(ba + da, wrap_row(b + db, (axis + 1) % 3),
                                                          wrap_row(c + dc, (axis + 2) % 3))];
                  plan.stored_count += !s;
                  s = 1;
                }
    return plan;
  }

  // The bricks along the axis with the fewest stored bricks (ties: the lower axis), numbered
  // along that axis, then the next, then the last.
  void build_bricks() {
    BrickPlan plan = plan_bricks(0);
    for (int axis = 1; axis < 3; ++axis) {
      if (params_.brick_axis >= 0 && params_.brick_axis != axis) continue;
      BrickPlan other = plan_bricks(axis);
      if (params_.brick_axis == axis || other.stored_count < plan.stored_count) plan = std::move(other);
    }
    axis_ = plan.axis;
    brick_dims_ = plan.dims;
    const std::size_t keys = plan.dims[0] * plan.dims[1] * plan.dims[2];
    brick_slot_.assign(keys, -1);
    for (std::size_t key = 0; key < keys; ++key)
      if (plan.stored[key]) {
        brick_slot_[key] = static_cast<std::int32_t>(brick_key_.size());
        brick_key_.push_back(key);
      }
    if (brick_key_.empty()) throw Error("fluid geometry: every cell is solid", "check the mask (0 = fluid, 1 = solid)");
    const std::size_t slots = kernels::lanes * brick_key_.size();
    if ((slots + 16) * L::q > std::numeric_limits<std::uint32_t>::max())
      throw Error("fluid geometry: " + std::to_string(slots) + " stored cells of " + std::to_string(L::q) +
                      " populations exceed the 32-bit population indices",
                  "coarsen the grid or split the domain into blocks");
    // Padded so that the Q arrays do not start a multiple of 4 KiB apart: equal low address bits
    // in 27 concurrent streams alias in the caches and the load-store unit.
    stride_ = slots + 16;
    fluid_brick_.assign(brick_key_.size(), -1);
    const int row_b = (axis_ + 1) % 3, row_c = (axis_ + 2) % 3;
    for (std::size_t brick = 0; brick < brick_key_.size(); ++brick) {
      const std::uint8_t fluid = plan.lanes_of[brick_key_[brick]];
      if (!fluid) continue;
      const std::array<int, 3> p = brick_position(brick);
      kernels::BrickRows r;
      for (int dc = -1; dc <= 1; ++dc)
        for (int db = -1; db <= 1; ++db)
          r.row[kernels::row_of(db, dc)] = static_cast<std::uint32_t>(
              kernels::lanes * brick_slot_[brick_key(p[0], wrap_row(p[1] + db, row_b), wrap_row(p[2] + dc, row_c))]);
      fluid_brick_[brick] = static_cast<std::int32_t>(rows_.size());
      rows_.push_back(r);
      fluid_lanes_.push_back(fluid);
    }
    dense_to_slot_.assign(geo_.cell_count(), -1);
    for (int z = 0; z < geo_.nz; ++z)
      for (int y = 0; y < geo_.ny; ++y)
        for (int x = 0; x < geo_.nx; ++x)
          if (!geo_.is_solid(x, y, z)) dense_to_slot_[geo_.index(x, y, z)] = static_cast<std::int32_t>(slot_at({x, y, z}));
    for (std::size_t brick = 0; brick < brick_key_.size(); ++brick)
      for (int l = 0; l < kernels::lanes; ++l)
        if (plan.lanes_of[brick_key_[brick]] >> l & 1)
          fluid_slots_.push_back(static_cast<std::int32_t>(kernels::lanes * brick + l));
  }

  // The links of fluid cells to anything but a fluid cell, and the outlet cells.
  // The link (cell, i) to anything but a fluid cell: the ghost slot the sweep writes for it,
  // x + c_i wrapped across the row axes only, and its partner and delta (see the top of the file).
  struct LinkPlan {
    enum Kind { streams, periodic, wall } kind = streams;
    std::uint32_t ghost = 0, partner = 0;
    double delta = 0;
  };
  // p: the coordinates of cell.
  LinkPlan plan_link(std::int32_t cell, const std::array<int, 3>& p, int i) const {
    std::array<int, 3> t, image;
    BoundaryKind crossed = BoundaryKind::Periodic;
    for (int a = 0; a < 3; ++a) {
      t[a] = image[a] = p[a] + L::c[i][a];
      if (t[a] >= 0 && t[a] < size(a)) continue;
      const FaceBoundary& face = geo_.faces[2 * a + (t[a] < 0 ? 0 : 1)];
      if (face.kind == BoundaryKind::Periodic) {
        image[a] = (t[a] + size(a)) % size(a);
        continue;
      }
      // A link through an edge or corner of the box takes the strictest face: walls, then
      // the inlet (so the inlet carries sum peak * profile less its corner links), then the
      // outlet (whose populations apply_outlet() overwrites after the copies).
      if (crossed == BoundaryKind::Periodic || rank(face.kind) < rank(crossed)) crossed = face.kind;
    }
    // Fluid to fluid streams inside the sweep, also across a periodic face of the row axes (the
    // brick table wraps those rows).
    const bool fluid_image = crossed == BoundaryKind::Periodic && !geo_.is_solid(image[0], image[1], image[2]);
    if (fluid_image && t[axis_] == image[axis_]) return {};
    LinkPlan l;
    const std::size_t target = slot_at(t);
    l.ghost = static_cast<std::uint32_t>(i * stride_ + target);
    if (fluid_image) {
      l.kind = LinkPlan::periodic;
      l.partner = static_cast<std::uint32_t>(i * stride_ + slot_at(image));
      return l;
    }
    std::array<double, 3> uw{0, 0, 0};
    if (crossed == BoundaryKind::MovingWall) {
      const int a = which_face_axis(p, i, BoundaryKind::MovingWall);
      uw = geo_.faces[2 * a + (p[a] + L::c[i][a] < 0 ? 0 : 1)].wall_velocity;
    } else if (crossed == BoundaryKind::VelocityInlet) {
      // Velocity bounce-back with the profile value of the cell the link leaves.
      uw[0] = geo_.face(Face::XMin).peak_velocity * geo_.inlet_profile[p[1] + geo_.ny * p[2]];
    }
    // Moving-wall bounce-back (Ladd 1994) with the mean density rho0:
    // f_opp(i)(x, t+1) = f*_i(x, t) - 2 w_i rho0 (c_i . u_w) / cs2.
    const double cu = L::c[i][0] * uw[0] + L::c[i][1] * uw[1] + L::c[i][2] * uw[2];
    l.kind = LinkPlan::wall;
    l.partner = static_cast<std::uint32_t>(L::opposite[i] * stride_ + cell);
    l.delta = -2.0 * L::w[i] * params_.rho0 * cu / cs2;
    return l;
  }

  // The links of each fluid brick, and the outlet cells. Bounce-back without a delta: a bit in
  // the brick's masks (bounce_, Q per brick with walls), closed by the kernel; the links with a
  // delta (moving walls, the inlet) and the periodic ones are copied one by one.
  void build_links() {
    bounce_of_.assign(rows_.size(), no_walls);
    moving_links_begin_.assign(rows_.size() + 1, 0);
    for (std::size_t b = 0; b < rows_.size(); ++b) {
      const auto own = static_cast<std::int32_t>(rows_[b].row[kernels::row_of(0, 0)]);
      std::uint8_t mask[L::q] = {};
      for (int i = 1; i < L::q; ++i)
        for (int l = 0; l < kernels::lanes; ++l) {
          if (!(fluid_lanes_[b] >> l & 1)) continue;
          const LinkPlan link = plan_link(own + l, coordinates(own + l), i);
          if (link.kind == LinkPlan::periodic) {
            links_.push_back({link.ghost, link.partner});
            link_brick_.push_back(static_cast<std::uint32_t>(b));
          } else if (link.kind == LinkPlan::wall && link.delta != 0) {
            moving_links_.push_back({link.ghost, link.partner, link.delta});
            ++moving_links_begin_[b + 1];
          } else if (link.kind == LinkPlan::wall) {
            mask[i] = static_cast<std::uint8_t>(mask[i] | 1u << l);
          }
        }
      if (std::any_of(mask, mask + L::q, [](std::uint8_t m) { return m != 0; })) {
        bounce_of_[b] = static_cast<std::uint32_t>(bounce_.size());
        bounce_.insert(bounce_.end(), mask, mask + L::q);
      }
    }
    for (std::size_t b = 0; b < rows_.size(); ++b) moving_links_begin_[b + 1] += moving_links_begin_[b];
    // In the order of the ghost slots: each direction's array is walked forward.
    {
      std::vector<std::size_t> order(links_.size());
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return links_[a].ghost < links_[b].ghost; });
      std::vector<Link> links(links_.size());
      std::vector<std::uint32_t> bricks(links_.size());
      for (std::size_t k = 0; k < order.size(); ++k) {
        links[k] = links_[order[k]];
        bricks[k] = link_brick_[order[k]];
      }
      links_ = std::move(links);
      link_brick_ = std::move(bricks);
    }
    if (geo_.face(Face::XMax).kind != BoundaryKind::Outlet) return;
    for (int z = 0; z < geo_.nz; ++z)
      for (int y = 0; y < geo_.ny; ++y) {
        const std::int32_t cell = dense_to_slot_[geo_.index(geo_.nx - 1, y, z)];
        const std::int32_t donor = dense_to_slot_[geo_.index(geo_.nx - 2, y, z)];
        if (cell >= 0 && donor >= 0) outlet_cells_.push_back({cell, donor});
      }
  }

  static int rank(BoundaryKind k) {
    switch (k) {
      case BoundaryKind::Wall: return 0;
      case BoundaryKind::MovingWall: return 1;
      case BoundaryKind::VelocityInlet: return 2;
      case BoundaryKind::Outlet: return 3;
      case BoundaryKind::Periodic: return 4;
    }
    return 4;
  }

  // The axis through whose face of the given kind the link (p, i) leaves the box.
  int which_face_axis(const std::array<int, 3>& p, int i, BoundaryKind kind) const {
    for (int a = 0; a < 3; ++a) {
      const int t = p[a] + L::c[i][a];
      if ((t < 0 || t >= size(a)) && geo_.faces[2 * a + (t < 0 ? 0 : 1)].kind == kind) return a;
    }
    return 0;
  }

  Geometry geo_;
  FluidParams params_;
  kernels::Relaxation relax_;
  bool has_body_force_ = false;
  int axis_ = 0;                               // the brick axis A
  std::array<std::size_t, 3> brick_dims_{};   // the grid of bricks around the box
  std::vector<std::int32_t> brick_slot_;       // brick_key -> storage number of the brick, -1 not stored
  std::vector<std::size_t> brick_key_;         // storage number -> brick_key
  std::vector<std::int32_t> fluid_brick_;      // storage number -> index into rows_, -1 for ghost bricks
  std::vector<kernels::BrickRows> rows_;       // the fluid bricks
  std::vector<std::uint8_t> fluid_lanes_;      // per fluid brick: bit l set for a fluid lane
  std::vector<std::int32_t> dense_to_slot_;    // fluid_index()
  std::vector<std::int32_t> fluid_slots_;      // the fluid cells' slots, in storage order
  std::size_t stride_ = 0;                     // distance between the arrays of two directions
  std::vector<double, HugePageAllocator<double>> f_;
  std::size_t peak_population_bytes_ = 0;      // StorageReport::peak_population_bytes
  std::size_t peak_force_field_bytes_ = 0;     // StorageReport::peak_force_field_bytes
  std::vector<Link> links_;                    // periodic, closed after the sweep
  std::vector<std::uint32_t> link_brick_;      // the fluid brick of each periodic link's cell
  static constexpr std::uint32_t no_walls = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint8_t> bounce_;           // bounce-back masks, Q per fluid brick with walls (lbm_sweep.hpp)
  std::vector<std::uint32_t> bounce_of_;       // fluid brick -> its masks in bounce_, or no_walls
  std::vector<MovingLink> moving_links_;       // bounce-back with a delta, closed after their brick
  std::vector<std::uint32_t> moving_links_begin_;  // brick b: moving_links_[begin[b] .. begin[b + 1])
  std::vector<OutletCell> outlet_cells_;
  ForceField force_;
  std::int64_t steps_ = 0;
  // Several ranks (distribute()): this rank's share of the sweep and of the copies after it.
  bool distributed_ = false;
  int rank_ = 0;
  std::vector<int> owner_;                     // per fluid brick
  std::vector<std::int32_t> held_brick_;       // storage number -> number among the held bricks, -1 not held
  std::size_t held_stride_ = 0;                // stride of the held populations f_ (held_stride())
  std::size_t held_bricks_ = 0;
  std::vector<std::uint32_t> owned_bricks_;
  std::size_t owned_cells_ = 0;
  std::vector<kernels::BrickRows> owned_rows_;         // per owned brick: rows_ in held slots
  std::vector<MovingLink> owned_moving_links_;         // in held indices
  std::vector<std::uint32_t> owned_moving_begin_;      // owned brick k: [begin[k], begin[k + 1])
  std::unordered_map<std::int32_t, std::array<double, 3>> held_velocity_;  // hold_velocity(), this step
  std::vector<Link> owned_links_;                      // in held indices
  std::vector<OutletCell> owned_outlets_;
  HaloExchange* exchange_ = nullptr;
  // Per parity (0 even): the owned bricks (k of owned_bricks_) in the order an overlapping sweep
  // takes them, its first boundary_bricks_ the ones writing what the rank sends (distribute()).
  std::vector<std::uint32_t> sweep_order_[2];
  std::array<std::size_t, 2> boundary_bricks_{0, 0};
};

}  // namespace

namespace {
[[noreturn]] void not_distributable() {
  throw Error("fluid: this solver cannot run on several ranks", "use the lattice Boltzmann solver of make_solver()");
}
}  // namespace
std::vector<BrickWeight> FluidSolver::fluid_bricks() const { not_distributable(); }
HaloPlan FluidSolver::halo_plan(std::span<const int>, int) const { not_distributable(); }
void FluidSolver::distribute(std::span<const int>, int, HaloExchange*) { not_distributable(); }
std::size_t FluidSolver::brick_of(std::int32_t) const { not_distributable(); }
void FluidSolver::state_slots(std::int32_t, std::vector<std::uint32_t>&) const { not_distributable(); }
std::span<double> FluidSolver::mutable_populations() { not_distributable(); }
std::span<const std::int32_t> FluidSolver::fluid_slots() const { not_distributable(); }
void FluidSolver::moments(std::span<const std::int32_t> cells, double* out) const {
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const std::array<double, 3> u = velocity(cells[k]);
    std::copy(u.begin(), u.end(), out + 4 * k);
    out[4 * k + 3] = density(cells[k]);
  }
}
WorstCell FluidSolver::worst_cell() const { not_distributable(); }
std::optional<Instability> FluidSolver::instability(const WorstCell&) const { not_distributable(); }
std::vector<std::vector<std::uint32_t>> FluidSolver::held_bricks(std::span<const int>, int) const { not_distributable(); }
std::size_t FluidSolver::stored_index(std::size_t whole) const { return whole; }
void FluidSolver::hold_velocity(std::int32_t, const std::array<double, 3>&) { not_distributable(); }
HaloPlan FluidSolver::halo_plan(std::span<const int>, int, int) const { not_distributable(); }
void FluidSolver::restore_rest(std::int64_t) { not_distributable(); }
std::size_t FluidSolver::restore_cells(std::span<const std::int64_t>, std::span<const double>) { not_distributable(); }
void FluidSolver::restore_pieces(std::int64_t, const ReadPopulations&, std::size_t) { not_distributable(); }

std::size_t HaloPlan::populations_per_step() const {
  std::size_t n = 0;
  for (const auto& phase : sends)
    for (const auto& list : phase) n += list.size();
  return n / 2;
}

Decomposition decompose(const FluidSolver& solver, int ranks) {
  const std::vector<BrickWeight> bricks = solver.fluid_bricks();
  const int axis = solver.storage().brick_axis;
  Decomposition best = decompose_bricks(bricks, ranks, axis, Curve::cells);
  if (ranks == 1) return best;
  Decomposition rows = decompose_bricks(bricks, ranks, axis, Curve::rows);
  if (solver.halo_plan(rows.owner, ranks).populations_per_step() <
      solver.halo_plan(best.owner, ranks).populations_per_step())
    best = std::move(rows);
  return best;
}

std::unique_ptr<FluidSolver> make_solver(const Geometry& geometry, const FluidParams& params, Storage storage) {
  validate(geometry, params);
  if (params.lattice == LatticeKind::D3Q19) return std::make_unique<LbmSolver<D3Q19>>(geometry, params, storage);
  return std::make_unique<LbmSolver<D3Q27>>(geometry, params, storage);
}

}  // namespace plexus::fluid

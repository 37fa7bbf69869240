// Lattice Boltzmann solver on the fluid cells only, with AA-pattern streaming in place.
//
// Storage: one array of populations, structure of arrays, f[i * stride + cell] over the n
// fluid cells (solid cells are neither stored nor updated), one table link[i * stride + cell]:
// the storage index of the population pair (cell, cell + c_i) — for a fluid neighbour
// (cell + c_i, i); for a bounce-back link (cell, opposite(i)).
//
// AA pattern (Bailey, Myre, Walsh, Lilja & Saar, ICPP 2009, "Accelerating lattice Boltzmann
// fluid flow simulations using graphics processors", sec. 4):
//   even step: read f_i at (cell, i), collide, write f*_i to (cell, opposite(i)) — all local;
//   odd step:  read f_i at link[opposite(i)], collide, write f*_i to link[i].
// Each step reads and writes the same Q locations per cell, so a step moves 2 Q 8 bytes of
// populations (432 B for D3Q27, 304 B for D3Q19) with no write-allocate traffic, plus Q 4
// bytes of link table on odd steps only. The link table makes halfway bounce-back implicit
// (Ladd, J. Fluid Mech. 271, 285 (1994)): after either step the population bounced back at
// a wall link of direction i sits at (cell, opposite(i)), where the moving-wall correction
// and the outlet copy act.
#include <cmath>
#include <cstring>
#include <new>
#include <cstdio>
#include <limits>
#include <string>

#include <sys/mman.h>

#include "plexus/common/error.hpp"
#include "plexus/fluid/lattice.hpp"
#include "plexus/fluid/lbm_kernels.hpp"
#include "plexus/fluid/lbm_sweep.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

std::string Instability::message() const {
  char where[160];
  std::snprintf(where, sizeof where, "fluid unstable at step %lld, cell (%d, %d, %d): ",
                static_cast<long long>(step), cell[0], cell[1], cell[2]);
  return where + cause + "; fix: " + fix;
}

namespace {

constexpr double cs = 0.57735026918962576;  // sqrt(1/3)
// Below this many fluid cells a step runs on one thread: forking costs more than it saves.
constexpr std::size_t parallel_threshold = 4096;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// Moving-wall bounce-back (Ladd, J. Fluid Mech. 271, 285 (1994)), with the mean density rho0:
// f_opp(i)(x, t+1) = f*_i(x, t) - 2 w_i rho0 (c_i . u_w) / cs2, added at storage index pop.
// Storage of the populations and the link table: aligned to 2 MiB and, on Linux, backed by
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

struct WallLink {
  std::uint32_t pop;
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
  LbmSolver(const Geometry& geometry, const FluidParams& params)
      : geo_(geometry), params_(params), relax_(kernels::relaxation(params.tau, params.magic)) {
    const std::size_t cells = geo_.cell_count();
    dense_to_fluid_.assign(cells, -1);
    for (std::size_t k = 0; k < cells; ++k)
      if (!geo_.solid[k]) {
        dense_to_fluid_[k] = static_cast<std::int32_t>(fluid_to_dense_.size());
        fluid_to_dense_.push_back(static_cast<std::int64_t>(k));
      }
    n_ = fluid_to_dense_.size();
    if (n_ == 0) throw Error("fluid geometry: every cell is solid", "check the mask (0 = fluid, 1 = solid)");
    // The Q arrays are padded so that they do not start a multiple of 4 KiB apart: equal
    // low address bits in 27 concurrent streams alias in the caches and the load-store unit.
    stride_ = (n_ + 7) / 8 * 8 + 16;
    if (stride_ * L::q >= kernels::split_tag)
      throw Error("fluid geometry: " + std::to_string(n_) + " fluid cells exceed the 31-bit link table",
                  "coarsen the grid or split the domain into blocks");
    has_body_force_ = params_.body_force[0] != 0 || params_.body_force[1] != 0 || params_.body_force[2] != 0;
    build_links();
    f_.resize(stride_ * L::q);
    for (std::size_t x = 0; x < n_; ++x) set_equilibrium(static_cast<std::int32_t>(x), params_.rho0, {0, 0, 0});
    force_.resize(n_);
  }

  void step() override {
    if (steps_ % 2 == 0)
      sweep<true>();
    else
      sweep<false>();
    for (const WallLink& w : wall_links_) f_[w.pop] += w.delta;
    ++steps_;
    for (const OutletCell& o : outlet_cells_) apply_outlet(o);
  }

  std::int64_t steps_done() const override { return steps_; }
  const Geometry& geometry() const override { return geo_; }
  const FluidParams& params() const override { return params_; }
  std::size_t fluid_cells() const override { return n_; }
  const std::int32_t* fluid_index() const override { return dense_to_fluid_.data(); }
  std::array<int, 3> coordinates(std::int32_t cell) const override {
    const std::int64_t k = fluid_to_dense_[cell];
    return {static_cast<int>(k % geo_.nx), static_cast<int>((k / geo_.nx) % geo_.ny),
            static_cast<int>(k / (static_cast<std::int64_t>(geo_.nx) * geo_.ny))};
  }
  ForceField& force_field() override { return force_; }

  std::array<double, 3> velocity(std::int32_t cell) const override {
    const kernels::Moments m = cell_moments(cell);
    return {m.u[0], m.u[1], m.u[2]};
  }
  double density(std::int32_t cell) const override { return cell_moments(cell).rho; }

  void set_equilibrium(std::int32_t cell, double rho, const std::array<double, 3>& u) override {
    for (int i = 0; i < L::q; ++i) f_[read_index(cell, i)] = kernels::equilibrium<L>(i, rho, u.data());
  }

  std::vector<double> velocity_field() const override {
    std::vector<double> u(3 * geo_.cell_count(), 0.0);
#pragma omp parallel for schedule(static) if (n_ >= parallel_threshold)
    for (std::size_t x = 0; x < n_; ++x) {
      const kernels::Moments m = cell_moments(static_cast<std::int32_t>(x));
      double* out = &u[3 * fluid_to_dense_[x]];
      out[0] = m.u[0];
      out[1] = m.u[1];
      out[2] = m.u[2];
    }
    return u;
  }

  std::vector<double> density_field() const override {
    std::vector<double> rho(geo_.cell_count(), 0.0);
#pragma omp parallel for schedule(static) if (n_ >= parallel_threshold)
    for (std::size_t x = 0; x < n_; ++x) rho[fluid_to_dense_[x]] = cell_moments(static_cast<std::int32_t>(x)).rho;
    return rho;
  }

  double total_mass() const override {
    double mass = 0;
#pragma omp parallel for reduction(+ : mass) schedule(static) if (n_ >= parallel_threshold)
    for (std::size_t k = 0; k < f_.size(); ++k) mass += f_[k];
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
        const std::int32_t cell = dense_to_fluid_[geo_.index(x, y, z)];
        if (cell >= 0) {
          const kernels::Moments m = cell_moments(cell);
          q += m.rho * m.u[0];
        }
      }
    return q / params_.rho0;
  }

  std::optional<Instability> check_stability() const override {
    double worst = 0;
    std::int32_t worst_cell = -1;
    bool not_finite = false;
    for (std::size_t x = 0; x < n_ && !not_finite; ++x) {
      const kernels::Moments m = cell_moments(static_cast<std::int32_t>(x));
      const double mach = std::sqrt(m.u[0] * m.u[0] + m.u[1] * m.u[1] + m.u[2] * m.u[2]) / cs;
      if (!std::isfinite(m.rho) || !std::isfinite(mach)) {
        not_finite = true;
        worst_cell = static_cast<std::int32_t>(x);
        worst = std::numeric_limits<double>::quiet_NaN();
      } else if (mach > worst) {
        worst = mach;
        worst_cell = static_cast<std::int32_t>(x);
      }
    }
    if (!not_finite && !(worst > params_.mach_limit)) return std::nullopt;
    Instability s;
    s.step = steps_;
    s.cell = coordinates(worst_cell);
    s.value = worst;
    s.cause = not_finite ? "density or velocity is NaN"
                         : "local Mach number " + num(worst) + " > limit " + num(params_.mach_limit);
    s.fix = "lower the inlet velocity or the driving force, refine the grid (smaller dx), or raise tau "
            "(now " + num(params_.tau) + ")";
    return s;
  }

  std::span<const double> populations() const override { return f_; }

  void restore(std::span<const double> populations, std::int64_t steps_done) override {
    if (populations.size() != f_.size() || steps_done < 0)
      throw Error("fluid checkpoint: " + std::to_string(populations.size()) + " populations at step " +
                      std::to_string(steps_done) + " for a solver holding " + std::to_string(f_.size()),
                  "restart with the geometry and lattice the checkpoint was written with");
    std::copy(populations.begin(), populations.end(), f_.begin());
    steps_ = steps_done;
  }

 private:
  // Storage index of the population f_i that the next step reads for cell x.
  std::size_t read_index(std::size_t x, int i) const {
    if (steps_ % 2 == 0) return static_cast<std::size_t>(i) * stride_ + x;
    return link_[static_cast<std::size_t>(L::opposite[i]) * stride_ + x];
  }

  // Body force plus the immersed-boundary force of a cell, or nullptr where both are zero.
  const double* cell_force(std::size_t x, double* g) const {
    const bool touched = force_.is_touched[x] != 0;
    if (!touched && !has_body_force_) return nullptr;
    g[0] = params_.body_force[0];
    g[1] = params_.body_force[1];
    g[2] = params_.body_force[2];
    if (touched) {
      g[0] += force_.g[3 * x];
      g[1] += force_.g[3 * x + 1];
      g[2] += force_.g[3 * x + 2];
    }
    return g;
  }

  // After the step: f_k(x) = f_k(d) + f_eq_k(rho0, u_d) - f_eq_k(rho_d, u_d) for each k entering
  // from beyond XMax. The storage slots of x written here belong to x alone (link table).
  void apply_outlet(const OutletCell& o) {
    double fd[L::q];
    for (int i = 0; i < L::q; ++i) fd[i] = f_[read_index(o.donor, i)];
    const kernels::Moments m = kernels::moments<L>(fd, nullptr);
    for (int i = 0; i < L::q; ++i)
      if (L::c[i][0] < 0)
        f_[read_index(o.cell, i)] = fd[i] + (params_.rho0 - m.rho) / m.rho * kernels::equilibrium<L>(i, m.rho, m.u);
  }

  kernels::Moments cell_moments(std::int32_t cell) const {
    double f[L::q], g[3];
    for (int i = 0; i < L::q; ++i) f[i] = f_[read_index(cell, i)];
    return kernels::moments<L>(f, cell_force(cell, g));
  }

  // One collide-and-stream sweep over all fluid cells (the hot loop): blocks of
  // kernels::lanes cells through the SIMD kernels of lbm_sweep.hpp, each block with or
  // without forcing as a whole, the last n mod lanes cells through the per-cell kernels.
  template <bool Even>
  void sweep() {
    if (params_.collision == Collision::BGK)
      sweep<Even, Collision::BGK>();
    else
      sweep<Even, Collision::TRT>();
  }

  template <bool Even, Collision C>
  void sweep() {
    const kernels::Streaming streaming{f_.data(), link_.data(), run_.data(), split_.data(), stride_,
                                       n_ / kernels::lanes};
    const std::uint8_t* const touched = force_.is_touched.data();
    const kernels::BlockForce force{force_.g.data(), {params_.body_force[0], params_.body_force[1], params_.body_force[2]}};
    const bool body = has_body_force_;
#pragma omp parallel for schedule(static) if (n_ >= parallel_threshold)
    for (std::size_t b = 0; b < streaming.blocks; ++b) {
      std::uint64_t any_touched;  // the lanes flags of the block at once
      static_assert(kernels::lanes == sizeof any_touched);
      std::memcpy(&any_touched, touched + b * kernels::lanes, sizeof any_touched);
      if (body || any_touched != 0)
        kernels::collide_stream_block<L, C, true, Even>(streaming, b, relax_, force);
      else
        kernels::collide_stream_block<L, C, false, Even>(streaming, b, relax_, force);
    }
    double* const f = f_.data();
    const std::uint32_t* const link = link_.data();
    const std::size_t stride = stride_;
    for (std::size_t x = streaming.blocks * kernels::lanes; x < n_; ++x) {
      double cell[L::q], g[3];
      for (int i = 0; i < L::q; ++i) cell[i] = f[Even ? i * stride + x : link[L::opposite[i] * stride + x]];
      if constexpr (C == Collision::BGK)
        kernels::collide_bgk<L>(cell, relax_, cell_force(x, g));
      else
        kernels::collide_trt<L>(cell, relax_, cell_force(x, g));
      for (int i = 0; i < L::q; ++i) f[Even ? L::opposite[i] * stride + x : link[i * stride + x]] = cell[i];
    }
  }

  // The link table and the boundary lists, from Geometry::solid and Geometry::faces.
  void build_links() {
    link_.resize(stride_ * L::q);
    const int size[3] = {geo_.nx, geo_.ny, geo_.nz};
    for (std::size_t x = 0; x < n_; ++x) {
      const std::array<int, 3> p = coordinates(static_cast<std::int32_t>(x));
      for (int i = 0; i < L::q; ++i) {
        const std::size_t bounce = static_cast<std::size_t>(L::opposite[i]) * stride_ + x;
        int t[3];
        BoundaryKind crossed = BoundaryKind::Periodic;
        for (int a = 0; a < 3; ++a) {
          t[a] = p[a] + L::c[i][a];
          if (t[a] >= 0 && t[a] < size[a]) continue;
          const FaceBoundary& face = geo_.faces[2 * a + (t[a] < 0 ? 0 : 1)];
          if (face.kind == BoundaryKind::Periodic) {
            t[a] = (t[a] + size[a]) % size[a];
            continue;
          }
          // A link through an edge or corner of the box takes the strictest face: walls, then
          // the inlet (so the inlet carries sum peak * profile less its corner links), then the
          // outlet (which overwrites every population entering its plane anyway).
          if (crossed == BoundaryKind::Periodic || rank(face.kind) < rank(crossed)) crossed = face.kind;
        }
        if (crossed == BoundaryKind::Periodic) {
          const std::int32_t target = dense_to_fluid_[geo_.index(t[0], t[1], t[2])];
          link_[static_cast<std::size_t>(i) * stride_ + x] =
              static_cast<std::uint32_t>(target >= 0 ? static_cast<std::size_t>(i) * stride_ + target : bounce);
          continue;
        }
        link_[static_cast<std::size_t>(i) * stride_ + x] = static_cast<std::uint32_t>(bounce);
        std::array<double, 3> uw{0, 0, 0};
        if (crossed == BoundaryKind::MovingWall) {
          const int a = which_face_axis(p, i, BoundaryKind::MovingWall);
          uw = geo_.faces[2 * a + (p[a] + L::c[i][a] < 0 ? 0 : 1)].wall_velocity;
        } else if (crossed == BoundaryKind::VelocityInlet) {
          // Velocity bounce-back with the profile value of the cell the link leaves.
          uw[0] = geo_.face(Face::XMin).peak_velocity * geo_.inlet_profile[p[1] + geo_.ny * p[2]];
        } else if (crossed == BoundaryKind::Outlet) {
          continue;  // the slot is overwritten by apply_outlet()
        }
        const double cu = L::c[i][0] * uw[0] + L::c[i][1] * uw[1] + L::c[i][2] * uw[2];
        if (cu != 0) wall_links_.push_back({static_cast<std::uint32_t>(bounce), -2.0 * L::w[i] * params_.rho0 * cu / cs2});
      }
    }
    kernels::build_run_table(link_.data(), L::q, stride_, n_ / kernels::lanes, run_, split_);
    if (geo_.face(Face::XMax).kind != BoundaryKind::Outlet) return;
    for (int z = 0; z < geo_.nz; ++z)
      for (int y = 0; y < geo_.ny; ++y) {
        const std::int32_t cell = dense_to_fluid_[geo_.index(geo_.nx - 1, y, z)];
        const std::int32_t donor = dense_to_fluid_[geo_.index(geo_.nx - 2, y, z)];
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
    const int size[3] = {geo_.nx, geo_.ny, geo_.nz};
    for (int a = 0; a < 3; ++a) {
      const int t = p[a] + L::c[i][a];
      if ((t < 0 || t >= size[a]) && geo_.faces[2 * a + (t < 0 ? 0 : 1)].kind == kind) return a;
    }
    return 0;
  }

  Geometry geo_;
  FluidParams params_;
  kernels::Relaxation relax_;
  bool has_body_force_ = false;
  std::size_t n_ = 0;       // fluid cells
  std::size_t stride_ = 0;  // distance between the arrays of two directions, >= n_
  std::vector<std::int32_t> dense_to_fluid_;
  std::vector<std::int64_t> fluid_to_dense_;
  std::vector<double, HugePageAllocator<double>> f_;
  std::vector<std::uint32_t, HugePageAllocator<std::uint32_t>> link_;
  std::vector<std::uint32_t, HugePageAllocator<std::uint32_t>> run_;  // kernels::Streaming::run
  std::vector<kernels::SplitRun> split_;                               // kernels::Streaming::split
  std::vector<WallLink> wall_links_;
  std::vector<OutletCell> outlet_cells_;
  ForceField force_;
  std::int64_t steps_ = 0;
};

}  // namespace

std::unique_ptr<FluidSolver> make_solver(const Geometry& geometry, const FluidParams& params) {
  validate(geometry, params);
  if (params.lattice == LatticeKind::D3Q19) return std::make_unique<LbmSolver<D3Q19>>(geometry, params);
  return std::make_unique<LbmSolver<D3Q27>>(geometry, params);
}

}  // namespace plexus::fluid

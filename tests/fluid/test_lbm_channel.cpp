// Plane channel flows against their analytic solutions (shared/reference/validation-data.md §5):
// force- and inlet-driven Poiseuille flow with second-order convergence, the BGK wall slip
// u_s = g (16 (tau - 1/2)^2 - 3) / (24 nu) of halfway bounce-back, TRT's tau-independent
// walls (Lambda = 3/16), and Couette flow exact at any tau. Quasi-2D: nz = 1, periodic.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "test_lbm_scenes.hpp"

namespace plexus::fluid {
namespace {

using testing::box;
using testing::convergence_order;
using testing::periodic;
using testing::run_to_steady;

struct Model {
  LatticeKind lattice;
  Collision collision;
  const char* name;
};
const Model models[] = {{LatticeKind::D3Q19, Collision::BGK, "D3Q19 BGK"},
                        {LatticeKind::D3Q27, Collision::BGK, "D3Q27 BGK"},
                        {LatticeKind::D3Q19, Collision::TRT, "D3Q19 TRT"},
                        {LatticeKind::D3Q27, Collision::TRT, "D3Q27 TRT"}};

double viscosity(double tau) { return (tau - 0.5) / 3.0; }

// Walls halfway outside the fluid layers y = 0 and y = N - 1: u = g/(2 nu) (y + 1/2)(N - 1/2 - y).
double poiseuille(double g, double nu, int n, int y) { return g / (2 * nu) * (y + 0.5) * (n - 0.5 - y); }

// Velocity profile u_x(y) at plane x (z = 0).
std::vector<double> profile(const FluidSolver& s, int x) {
  const Geometry& g = s.geometry();
  std::vector<double> u = s.velocity_field();
  std::vector<double> p(g.ny);
  for (int y = 0; y < g.ny; ++y) p[y] = u[3 * g.index(x, y, 0)];
  return p;
}

double relative_l2(const std::vector<double>& u, const std::vector<double>& exact) {
  double e = 0, r = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    e += (u[k] - exact[k]) * (u[k] - exact[k]);
    r += exact[k] * exact[k];
  }
  return std::sqrt(e / r);
}

// Force-driven channel of width n, peak velocity u_max; returns the steady profile.
std::vector<double> force_driven(const Model& m, double tau, int n, double u_max, double* g_out) {
  Geometry geo = box(1, n, 1);
  periodic(geo, 0);
  periodic(geo, 2);
  FluidParams p;
  p.lattice = m.lattice;
  p.collision = m.collision;
  p.tau = tau;
  const double g = 8 * viscosity(tau) * u_max / (double(n) * n);
  p.body_force = {g, 0, 0};
  auto s = make_solver(geo, p);
  run_to_steady(*s, 1e-12, 400000);
  *g_out = g;
  return profile(*s, 0);
}

TEST(LbmPoiseuille, ForceDrivenBgkConvergesAtSecondOrder) {
  const double tau = 0.8, u_max = 0.02;
  for (const Model& m : models) {
    if (m.collision != Collision::BGK) continue;
    SCOPED_TRACE(m.name);
    std::vector<double> res, err;
    for (int n : {8, 16, 32}) {
      double g;
      const std::vector<double> u = force_driven(m, tau, n, u_max, &g);
      std::vector<double> exact(n);
      for (int y = 0; y < n; ++y) exact[y] = poiseuille(g, viscosity(tau), n, y);
      res.push_back(n);
      err.push_back(relative_l2(u, exact));
    }
    EXPECT_LT(err[0], 0.02);  // 8 cells across: about 1 %
    EXPECT_GT(convergence_order(res, err), 1.8) << err[0] << " " << err[1] << " " << err[2];
  }
}

// With Lambda = 3/16 the parabola is the exact discrete solution: no slip, no resolution error.
TEST(LbmPoiseuille, ForceDrivenTrtIsExactAtEveryResolution) {
  for (const Model& m : models) {
    if (m.collision != Collision::TRT) continue;
    SCOPED_TRACE(m.name);
    for (int n : {8, 16, 32}) {
      double g;
      const std::vector<double> u = force_driven(m, 0.8, n, 0.02, &g);
      std::vector<double> exact(n);
      for (int y = 0; y < n; ++y) exact[y] = poiseuille(g, viscosity(0.8), n, y);
      EXPECT_LT(relative_l2(u, exact), 1e-9) << "n = " << n;
    }
  }
}

TEST(LbmPoiseuille, BgkWallSlipFollowsTheHalfwayBounceBackFormula) {
  const int n = 12;
  for (const Model& m : models) {
    if (m.collision != Collision::BGK) continue;
    SCOPED_TRACE(m.name);
    for (double tau : {0.6, 0.5 + std::sqrt(3.0) / 4, 1.2, 2.0}) {
      double g;
      const std::vector<double> u = force_driven(m, tau, n, 0.02, &g);
      const double nu = viscosity(tau);
      const double slip = g * (16 * (tau - 0.5) * (tau - 0.5) - 3) / (24 * nu);
      for (int y = 0; y < n; ++y)
        EXPECT_NEAR(u[y] - poiseuille(g, nu, n, y), slip, 1e-9 * 0.02) << "tau = " << tau << ", y = " << y;
    }
  }
}

TEST(LbmPoiseuille, TrtWallSlipIsIndependentOfTau) {
  const int n = 12;
  for (const Model& m : models) {
    if (m.collision != Collision::TRT) continue;
    SCOPED_TRACE(m.name);
    for (double tau : {0.6, 1.0, 2.0, 4.0}) {
      double g;
      const std::vector<double> u = force_driven(m, tau, n, 0.02, &g);
      for (int y = 0; y < n; ++y)
        EXPECT_NEAR(u[y], poiseuille(g, viscosity(tau), n, y), 1e-9 * 0.02) << "tau = " << tau << ", y = " << y;
    }
  }
}

// Velocity inlet on XMin with the parabolic profile, zero-gradient outlet on XMax: the
// developed mass flux rho u / rho0 in the middle of the channel is the parabola of the inlet
// (the velocity itself carries the O(Ma^2) compressibility of the pressure drop, 1 % here).
TEST(LbmPoiseuille, InletDrivenConvergesAtSecondOrder) {
  const double tau = 0.8, u_max = 0.02;
  for (const Model& m : {models[1], models[2]}) {
    SCOPED_TRACE(m.name);
    std::vector<double> res, err;
    for (int n : {8, 12, 16}) {
      Geometry geo = box(2 * n, n, 1);
      periodic(geo, 2);
      geo.face(Face::XMin).kind = BoundaryKind::VelocityInlet;
      geo.face(Face::XMin).peak_velocity = u_max;
      geo.face(Face::XMax).kind = BoundaryKind::Outlet;
      std::vector<double> exact(n);
      geo.inlet_profile.resize(n);
      for (int y = 0; y < n; ++y) {
        const double s = (y + 0.5) / n;
        geo.inlet_profile[y] = 4 * s * (1 - s);
        exact[y] = u_max * geo.inlet_profile[y];
      }
      FluidParams p;
      p.lattice = m.lattice;
      p.collision = m.collision;
      p.tau = tau;
      auto s = make_solver(geo, p);
      for (int x = 0; x < geo.nx; ++x)
        for (int y = 0; y < n; ++y) s->set_equilibrium(s->fluid_index()[geo.index(x, y, 0)], 1.0, {exact[y], 0, 0});
      run_to_steady(*s, 1e-9, 100000);
      const std::vector<double> u = profile(*s, n);
      const std::vector<double> rho = s->density_field();
      std::vector<double> flux(n);
      for (int y = 0; y < n; ++y) flux[y] = rho[geo.index(n, y, 0)] * u[y];
      res.push_back(n);
      err.push_back(relative_l2(flux, exact));
    }
    EXPECT_LT(err[0], 0.03);
    EXPECT_GT(convergence_order(res, err), 1.8) << err[0] << " " << err[1] << " " << err[2];
  }
}

// Moving-wall bounce-back: the linear profile is the exact discrete solution at any tau.
TEST(LbmCouette, ExactToRoundOffAtAnyTau) {
  const int n = 8;
  const double u_wall = 0.05;
  for (const Model& m : models) {
    SCOPED_TRACE(m.name);
    for (double tau : {0.6, 1.0, 3.0}) {
      Geometry geo = box(1, n, 1);
      periodic(geo, 0);
      periodic(geo, 2);
      geo.face(Face::YMax).kind = BoundaryKind::MovingWall;
      geo.face(Face::YMax).wall_velocity = {u_wall, 0, 0};
      FluidParams p;
      p.lattice = m.lattice;
      p.collision = m.collision;
      p.tau = tau;
      auto s = make_solver(geo, p);
      // Round-off: in a steady state the same rounding repeats every step, and the density
      // drifts by ~1e-16 per step; over the ~10^4 steps to steady state that is ~1e-12.
      run_to_steady(*s, 1e-14, 50000);
      const std::vector<double> u = profile(*s, 0);
      for (int y = 0; y < n; ++y)
        EXPECT_NEAR(u[y], u_wall * (y + 0.5) / n, 1e-11 * u_wall) << "tau = " << tau << ", y = " << y;
    }
  }
}

}  // namespace
}  // namespace plexus::fluid

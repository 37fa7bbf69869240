// Three-dimensional and unsteady flows against their analytic solutions
// (shared/reference/validation-data.md §5): the square-duct series solution and the
// viscous decay of the Taylor-Green vortex.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "test_lbm_scenes.hpp"

namespace plexus::fluid {
namespace {

using testing::box;
using testing::periodic;
using testing::run_to_steady;

// Force-driven square duct -a < y, z < a, walls halfway outside the fluid cells, x periodic.
// Series solution: u_max = 0.294685 G a^2 / mu at the centre.
TEST(LbmSquareDuct, CentreVelocityMatchesTheSeriesSolution) {
  const int n = 16;  // cells across; a = n / 2
  const double tau = 0.8, nu = (tau - 0.5) / 3, a = n / 2.0, u_target = 0.02;
  const double g = u_target * nu / (0.294685 * a * a);
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27}) {
    SCOPED_TRACE(lattice == LatticeKind::D3Q19 ? "D3Q19" : "D3Q27");
    Geometry geo = box(1, n, n);
    periodic(geo, 0);
    FluidParams p;
    p.lattice = lattice;
    p.collision = Collision::TRT;
    p.tau = tau;
    p.body_force = {g, 0, 0};
    auto s = make_solver(geo, p);
    run_to_steady(*s, 1e-9, 100000);
    // Series solution of validation-data.md §5 at (y, z) from the duct axis.
    auto series = [&](double y, double z) {
      double sum = 0;
      for (int k = 1; k < 80; k += 2) {
        const double kp = k * std::numbers::pi / (2 * a);
        sum += ((k - 1) / 2 % 2 ? -1.0 : 1.0) * (1 - std::cosh(kp * z) / std::cosh(kp * a)) * std::cos(kp * y) /
               (double(k) * k * k);
      }
      return 16 * g * a * a / (nu * std::pow(std::numbers::pi, 3)) * sum;
    };
    ASSERT_NEAR(series(0, 0) / (g * a * a / nu), 0.294685, 1e-6);  // the reference value
    // Every cell, L2 over the cross-section; cell (y, z) sits at (y + 1/2 - a, z + 1/2 - a).
    const std::vector<double> u = s->velocity_field();
    double e = 0, r = 0;
    for (int z = 0; z < n; ++z)
      for (int y = 0; y < n; ++y) {
        const double exact = series(y + 0.5 - a, z + 0.5 - a);
        const double d = u[3 * geo.index(0, y, z)] - exact;
        e += d * d;
        r += exact * exact;
      }
    EXPECT_LT(std::sqrt(e / r), 0.005);  // TRT, 16 cells across
  }
}

// u = U (sin kx cos ky, -cos kx sin ky, 0) decays as exp(-nu (kx^2 + ky^2) t).
TEST(LbmTaylorGreen, DecayRateWithinOnePercent) {
  const int n = 32;
  const double tau = 0.7, nu = (tau - 0.5) / 3, u0 = 0.01, k = 2 * std::numbers::pi / n;
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27}) {
    for (Collision collision : {Collision::BGK, Collision::TRT}) {
      Geometry geo = box(n, n, 1);
      for (int a = 0; a < 3; ++a) periodic(geo, a);
      FluidParams p;
      p.lattice = lattice;
      p.collision = collision;
      p.tau = tau;
      auto s = make_solver(geo, p);
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
          const double ux = u0 * std::sin(k * x) * std::cos(k * y), uy = -u0 * std::cos(k * x) * std::sin(k * y);
          // Pressure of the vortex: p = -rho U^2 (cos 2kx + cos 2ky) / 4, rho = 1 + p / cs2.
          const double rho = 1 - 0.75 * u0 * u0 * (std::cos(2 * k * x) + std::cos(2 * k * y));
          s->set_equilibrium(s->fluid_index()[geo.index(x, y, 0)], rho, {ux, uy, 0});
        }
      auto amplitude = [&] {
        const std::vector<double> u = s->velocity_field();
        double e = 0;
        for (double v : u) e += v * v;
        return std::sqrt(e);
      };
      for (int t = 0; t < 50; ++t) s->step();  // let the non-equilibrium part settle
      const double a0 = amplitude();
      const int steps = 500;
      for (int t = 0; t < steps; ++t) s->step();
      const double rate = std::log(a0 / amplitude()) / steps;
      EXPECT_NEAR(rate, 2 * nu * k * k, 0.01 * 2 * nu * k * k)
          << (lattice == LatticeKind::D3Q19 ? "D3Q19 " : "D3Q27 ") << (collision == Collision::BGK ? "BGK" : "TRT");
    }
  }
}

}  // namespace
}  // namespace plexus::fluid

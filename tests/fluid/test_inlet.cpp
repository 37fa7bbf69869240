// Inlet profile (inlet.hpp) against the plane Poiseuille parabola and the rectangular-duct series
// (validation-data.md section 5), with disconnected openings and refused planes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "plexus/common/error.hpp"
#include "plexus/fluid/inlet.hpp"
#include "plexus/fluid/shapes.hpp"

namespace plexus::fluid {
namespace {

// Plates half a cell outside cells 0 and H - 1: u ~ s (H - s), s = z + 1/2.
double parabola(double s, double H) { return s * (H - s); }

TEST(InletProfile, PlatesAtZGiveTheParabolaExactly) {
  // Shortley-Weller is exact for quadratics: only the SOR tolerance remains.
  const int H = 16;
  const Geometry g = plate_channel({4, 3, H}, Axis::Z, inlet_outlet_ends(0.01));
  ASSERT_EQ(g.inlet_profile.size(), std::size_t(3 * H));
  const double peak = parabola(H / 2.0 - 0.5, H);
  for (int z = 0; z < H; ++z)
    for (int y = 0; y < 3; ++y) EXPECT_NEAR(g.inlet_profile[y + 3 * z], parabola(z + 0.5, H) / peak, 1e-9);
}

TEST(InletProfile, PlatesAtYGiveTheParabolaExactly) {
  const int H = 9;
  const Geometry g = plate_channel({2, H, 2}, Axis::Y, inlet_outlet_ends(0.01));
  const double peak = parabola(4.5, H);  // odd H: the centre cell sits on the maximum
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < H; ++y) EXPECT_NEAR(g.inlet_profile[y + H * z], parabola(y + 0.5, H) / peak, 1e-9);
}

// Rectangular duct -a < y < a, -b < z < b (validation-data.md section 5), up to the factor 16 G a^2/(mu pi^3).
double duct_series(double y, double z, double a, double b) {
  double u = 0;
  for (int n = 1; n < 200; n += 2) {
    const double k = n * std::numbers::pi / (2 * a);
    const double sign = ((n - 1) / 2) % 2 == 0 ? 1.0 : -1.0;
    u += sign * (1 - std::cosh(k * z) / std::cosh(k * b)) * std::cos(k * y) / (n * n * n);
  }
  return u;
}

// Largest difference between the computed profile and the series normalised by its own maximum.
double duct_error(int ny, int nz, double* mean_over_max = nullptr) {
  const Geometry g = rectangular_duct({2, ny, nz}, inlet_outlet_ends(0.01));
  const double a = ny / 2.0, b = nz / 2.0;
  const double peak = duct_series(0, 0, a, b);
  double error = 0, sum = 0;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y) {
      const double exact = duct_series(y + 0.5 - a, z + 0.5 - b, a, b) / peak;
      error = std::max(error, std::abs(g.inlet_profile[y + ny * z] - exact));
      sum += g.inlet_profile[y + ny * z];
    }
  if (mean_over_max) *mean_over_max = sum / (ny * nz) / *std::max_element(g.inlet_profile.begin(), g.inlet_profile.end());
  return error;
}

TEST(InletProfile, SquareDuctConvergesToTheSeriesAtSecondOrder) {
  double ratio = 0;
  const double e10 = duct_error(10, 10), e20 = duct_error(20, 20), e40 = duct_error(40, 40, &ratio);
  // Measured 1.69e-2, 4.24e-3, 1.06e-3: e = 1.7 / n^2.
  EXPECT_LT(e40, 1.2e-3);
  EXPECT_GT(std::log2(e10 / e20), 1.8);
  EXPECT_GT(std::log2(e20 / e40), 1.8);
  // Square duct: mean / max = 0.140577 / 0.294685 (validation-data.md section 5); the cell
  // average and the cell-centre maximum carry their own O(h^2) error.
  EXPECT_NEAR(ratio, 0.140577 / 0.294685, 1.2e-3);  // measured 0.477899 vs 0.477041
}

TEST(InletProfile, RectangularDuctMatchesTheSeries) {
  // Aspect ratio 2; measured 4.3e-3, the square duct's 1.7 / n^2 law at n = 16 would allow 6.6e-3.
  EXPECT_LT(duct_error(32, 16), 5e-3);
}

// Periodic in y, plates at z, a solid strip at z = 8, 9: openings of 8 and 11 cells.
Geometry two_slots() {
  Geometry g = plate_channel({3, 2, 21}, Axis::Z, inlet_outlet_ends(0.01));
  for (int z : {8, 9})
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 3; ++x) g.solid[g.index(x, y, z)] = 1;
  return g;
}

TEST(InletProfile, DisconnectedOpeningsShareOnePressureGradient) {
  const InletProfile p = poiseuille_inlet_profile(two_slots());
  EXPECT_EQ(p.openings, 2);
  const double peak = parabola(5.5, 11);  // the wide slot's centre cell
  for (int y = 0; y < 2; ++y) {
    for (int z = 0; z < 8; ++z) EXPECT_NEAR(p.u[y + 2 * z], parabola(z + 0.5, 8) / peak, 1e-9);
    EXPECT_EQ(p.u[y + 2 * 8], 0.0);
    EXPECT_EQ(p.u[y + 2 * 9], 0.0);
    for (int z = 10; z < 21; ++z) EXPECT_NEAR(p.u[y + 2 * z], parabola(z - 10 + 0.5, 11) / peak, 1e-9);
  }
}

TEST(InletProfile, DisconnectedOpeningsWithEqualPeaks) {
  const InletProfile p = poiseuille_inlet_profile(two_slots(), OpeningScaling::EqualPeak);
  for (int z = 0; z < 8; ++z) EXPECT_NEAR(p.u[2 * z], parabola(z + 0.5, 8) / parabola(3.5, 8), 1e-9);
  for (int z = 10; z < 21; ++z) EXPECT_NEAR(p.u[2 * z], parabola(z - 10 + 0.5, 11) / parabola(5.5, 11), 1e-9);
}

TEST(InletProfile, OneCellGapHasItsExactValue) {
  // A single fluid cell between two walls: -u'' = 1 with walls at +-1/2 gives 1/8 at the centre,
  // normalised to 1; the cell next to it along a periodic y keeps the same value.
  const Geometry g = plate_channel({2, 3, 1}, Axis::Z, inlet_outlet_ends(0.01));
  for (double u : g.inlet_profile) EXPECT_NEAR(u, 1.0, 1e-12);
}

TEST(InletProfile, RefusesAClosedInletPlane) {
  Geometry g = rectangular_duct({3, 4, 4}, periodic_ends());
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y) g.solid[g.index(0, y, z)] = 1;
  EXPECT_THROW(poiseuille_inlet_profile(g), Error);
}

TEST(InletProfile, RefusesAnOpeningWithoutWalls) {
  Geometry g = rectangular_duct({3, 4, 4}, periodic_ends());
  for (Face f : {Face::YMin, Face::YMax, Face::ZMin, Face::ZMax}) g.face(f).kind = BoundaryKind::Periodic;
  EXPECT_THROW(poiseuille_inlet_profile(g), Error);
}

TEST(InletProfile, OnlyForAVelocityInlet) {
  EXPECT_TRUE(rectangular_duct({3, 4, 4}, periodic_ends()).inlet_profile.empty());
  EXPECT_EQ(rectangular_duct({3, 4, 5}, inlet_outlet_ends(0.01)).inlet_profile.size(), 20u);
}

}  // namespace
}  // namespace plexus::fluid

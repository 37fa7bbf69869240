// The wall distance field, the cell-wall repulsion and the nodes-in-solid count (contact.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "plexus/fluid/contact.hpp"
#include "plexus/fluid/shapes.hpp"

using namespace plexus::fluid;

namespace {

// Plates at z (Wall faces at z = -1/2 and z = nz - 1/2), periodic in x and y.
Geometry plates(int nz) { return plate_channel({8, 8, nz}, Axis::Z, periodic_ends()); }

// Brute-force distance from cell centre c to the nearest solid cell centre of the box grown
// by `pad` cells with the same face rules as the field (periodic wrap, solid beyond walls).
double brute_distance(const Geometry& g, int x, int y, int z, bool want_solid, int reach) {
  double best = 1e9;
  for (int k = -reach; k <= reach; ++k)
    for (int j = -reach; j <= reach; ++j)
      for (int i = -reach; i <= reach; ++i) {
        std::array<int, 3> c{x + i, y + j, z + k};
        const std::array<int, 3> n{g.nx, g.ny, g.nz};
        bool solid = false, decided = false;
        for (int a = 0; a < 3 && !decided; ++a) {
          if (c[a] >= 0 && c[a] < n[a]) continue;
          const auto kind = g.faces[2 * a + (c[a] < 0 ? 0 : 1)].kind;
          if (kind == BoundaryKind::Periodic) {
            c[a] = (c[a] % n[a] + n[a]) % n[a];
          } else if (kind == BoundaryKind::Wall || kind == BoundaryKind::MovingWall) {
            solid = decided = true;
          } else {
            c[a] = std::clamp(c[a], 0, n[a] - 1);
          }
        }
        if (!decided) solid = g.is_solid(c[0], c[1], c[2]);
        if (solid == want_solid) best = std::min(best, std::sqrt(double(i * i + j * j + k * k)));
      }
  return best;
}

}  // namespace

// Between plates the distance is linear in z and trilinear interpolation is exact: d = z + 1/2
// near the lower plate, nz - 1/2 - z near the upper one, negative beyond.
// Kills: the -1/2 offset of the halfway wall dropped; the solid side left unsigned.
TEST(WallDistance, IsExactBetweenPlatesAndSignedBeyondThem) {
  const Geometry g = plates(12);
  const WallDistance d(g, 3.0);
  for (double z : {-1.2, -0.5, -0.3, 0.0, 0.25, 1.0, 1.7, 2.5}) {
    const double X[3] = {3.3, 4.1, z};
    std::array<double, 3> grad;
    EXPECT_NEAR(d.at(X, &grad), z + 0.5, 1e-6) << "z = " << z;
    EXPECT_NEAR(grad[0], 0.0, 1e-6);
    EXPECT_NEAR(grad[1], 0.0, 1e-6);
    EXPECT_NEAR(grad[2], 1.0, 1e-6) << "the gradient points away from the lower plate";
    const double Y[3] = {5.9, 0.2, 11.0 - z};
    EXPECT_NEAR(d.at(Y, &grad), z + 0.5, 1e-6) << "upper plate, z = " << 11.0 - z;
    EXPECT_NEAR(grad[2], -1.0, 1e-6);
  }
  // Clamped at the reach, however far the wall.
  const double mid[3] = {1, 1, 5.5};
  EXPECT_LE(d.at(mid), 5.5 + 1e-9);
}

// The separable transform against a brute-force search on a random geometry, with periodic,
// wall, inlet and outlet faces. Kills: a wrong parabola intersection in distance_1d; one axis'
// pass skipped; the periodic wrap of the grown box.
TEST(WallDistance, MatchesBruteForceOnARandomGeometry) {
  Geometry g = plate_channel({14, 11, 9}, Axis::Z, inlet_outlet_ends(0.01));
  std::mt19937 rng(7);
  std::bernoulli_distribution solid(0.08);
  for (auto& s : g.solid) s = solid(rng);
  const int reach = 4;
  const WallDistance d(g, reach);
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        const bool s = g.is_solid(x, y, z);
        const double expected = s ? -(brute_distance(g, x, y, z, false, reach + 2) - 0.5)
                                  : brute_distance(g, x, y, z, true, reach + 2) - 0.5;
        if (std::abs(expected) > reach) continue;  // beyond the reach the field is clamped
        const double X[3] = {double(x), double(y), double(z)};
        ASSERT_NEAR(d.at(X), expected, 1e-6) << "cell " << x << " " << y << " " << z;
      }
}

// Around a round pillar the field is the staircase's: the halfway surface around cell centres
// inside the circle lies within half a cell diagonal (sqrt(2)/2 in the plane) of the cylinder, so
// the distance is within that of r - R, and its gradient points outwards, within 60 degrees of the radius (the
// staircase's faces are normal to x or y, up to 45 degrees off, and interpolation mixes them).
TEST(WallDistance, AroundAPillarIsWithinHalfACellDiagonalOfTheCylinder) {
  const Pillar p{16, 16, 5};
  const Geometry g = pillar_channel({32, 32, 16}, std::span<const Pillar>(&p, 1), true, periodic_ends());
  const WallDistance d(g, 4.0);
  for (double angle = 0; angle < 2 * M_PI; angle += 0.37)
    for (double r : {5.2, 5.8, 6.5, 7.5}) {
      const double X[3] = {16 + r * std::cos(angle), 16 + r * std::sin(angle), 7.5};
      std::array<double, 3> grad;
      EXPECT_NEAR(d.at(X, &grad), r - 5, M_SQRT1_2 + 1e-9) << "r = " << r << ", angle " << angle;
      const double radial = grad[0] * std::cos(angle) + grad[1] * std::sin(angle);
      EXPECT_GT(radial, 0.5 * std::hypot(grad[0], grad[1])) << "r = " << r << ", angle " << angle;
    }
}

// F = S (R/d - 1) away from the wall inside the range, nothing beyond, at most 9 S.
// Kills: the force's sign flipped; the range cut missing; the cap at d = R/10 missing.
TEST(WallRepulsion, FollowsTheSoftWallLaw) {
  const Geometry g = plates(12);
  const WallDistance d(g, 3.0);
  const WallRepulsion rep{1.5, 2.0};
  const std::vector<double> X{2, 2, 0.0, 2, 2, 0.5, 2, 2, 0.9, 2, 2, 1.2, 2, 2, -2.0, 2, 2, 10.8};
  std::vector<double> F(X.size(), 0.0);
  add_wall_forces(d, rep, X, F);
  const auto law = [&](double dist) { return rep.strength * (rep.range / std::max(dist, 0.1 * rep.range) - 1); };
  EXPECT_NEAR(F[2], law(0.5), 1e-9);
  EXPECT_NEAR(F[5], law(1.0), 1e-9);
  EXPECT_NEAR(F[8], law(1.4), 1e-9);
  EXPECT_EQ(F[11], 0.0) << "d = 1.7 is beyond the range 1.5";
  EXPECT_NEAR(F[14], 9 * rep.strength, 1e-9) << "a node inside the solid is pushed out with 9 S";
  EXPECT_NEAR(F[17], -law(0.7), 1e-9) << "the upper plate pushes down";
  for (std::size_t i = 0; i < F.size(); i += 3) {
    EXPECT_EQ(F[i], 0.0);
    EXPECT_EQ(F[i + 1], 0.0);
  }
}

// The force is the negative gradient of E = S (R ln(R/d) - R + d): central differences of E
// along z match it where the wall is flat.
TEST(WallRepulsion, IsTheGradientOfItsEnergy) {
  const Geometry g = plates(12);
  const WallDistance d(g, 3.0);
  const WallRepulsion rep{1.5, 2.0};
  const auto energy = [&](double z) {
    const double X[3] = {2, 2, z};
    const double dist = d.at(X);
    return dist >= rep.range ? 0.0 : rep.strength * (rep.range * std::log(rep.range / dist) - rep.range + dist);
  };
  for (double z : {0.0, 0.3, 0.6, 0.85}) {
    std::vector<double> X{2, 2, z}, F(3, 0.0);
    add_wall_forces(d, rep, X, F);
    const double h = 1e-5;
    EXPECT_NEAR(F[2], -(energy(z + h) - energy(z - h)) / (2 * h), 1e-6) << "z = " << z;
  }
}

// A cell of 60 points on an ellipsoid (semi-axes 3, 2, 1.2) around c, tilted in x-z by `tilt`.
std::vector<double> ellipsoid_cell(const std::array<double, 3>& c, double tilt, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> X;
  for (int i = 0; i < 60; ++i) {
    const double t = 2 * M_PI * i / 60.0, p = std::acos(u(rng));
    const double x = 3 * std::sin(p) * std::cos(t), y = 2 * std::sin(p) * std::sin(t), z = 1.2 * std::cos(p);
    X.insert(X.end(), {c[0] + x * std::cos(tilt) - z * std::sin(tilt), c[1] + y, c[2] + x * std::sin(tilt) + z * std::cos(tilt)});
  }
  return X;
}

// (du_i - du_j) . (x_i - x_j) = 0 for every pair: du is the field of a rigid motion.
double largest_strain_rate(const std::vector<double>& X, const std::vector<double>& du) {
  double worst = 0;
  for (std::size_t i = 1; i < X.size() / 3; ++i)
    for (std::size_t j = 0; j < i; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += (du[3 * i + k] - du[3 * j + k]) * (X[3 * i + k] - X[3 * j + k]);
      worst = std::max(worst, std::abs(dot));
    }
  return worst;
}

// A tilted cell carried into the lower plate (uniform velocity towards it, plus non-rigid noise as
// a flow field has): afterwards no node within the gap approaches the wall, the change is a rigid
// motion of the whole cell, it turns the cell about its contact (the far end still sinks), and it
// costs no more kinetic energy than the smallest translation that would do. A second cell far from
// the wall and a third receding from it are left alone.
// Kills (checked): the change added to the contact nodes only (not rigid); impulses allowed to be
// negative (contact nodes left approaching); the rotation dropped (contact nodes left approaching,
// and the far end no longer sinks).
TEST(HoldOffWalls, StopsTheApproachByARigidMotionOfTheCell) {
  const Geometry g = plates(16);
  const WallDistance d(g, 4.0);
  const double gap = 0.5;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1e-5);
  std::vector<double> X = ellipsoid_cell({6, 5, 1.0}, 0.15, rng);  // lowest end within the gap
  const std::vector<double> far = ellipsoid_cell({6, 5, 7.5}, 0.0, rng), receding = ellipsoid_cell({8, 9, 1.0}, 0.15, rng);
  X.insert(X.end(), far.begin(), far.end());
  X.insert(X.end(), receding.begin(), receding.end());
  std::vector<double> u(X.size());
  for (std::size_t i = 0; i < X.size() / 3; ++i) {
    const double w = i < 120 ? -1e-3 : 1e-3;  // cells 0 and 1 sink, cell 2 rises
    u[3 * i] = 2e-3 + noise(rng);
    u[3 * i + 1] = noise(rng);
    u[3 * i + 2] = w + noise(rng);
  }
  const std::vector<double> before = u;
  const std::size_t cells[3] = {60, 60, 60};
  const std::size_t held = hold_off_walls(d, gap, X, cells, u);
  ASSERT_GT(held, 0u);
  std::vector<double> du(180);
  double energy = 0, far_end = 1e9;
  std::size_t far_node = 0;
  for (std::size_t i = 0; i < 60; ++i) {
    for (int k = 0; k < 3; ++k) du[3 * i + k] = u[3 * i + k] - before[3 * i + k];
    energy += du[3 * i] * du[3 * i] + du[3 * i + 1] * du[3 * i + 1] + du[3 * i + 2] * du[3 * i + 2];
    if (-X[3 * i] < far_end) far_end = -X[3 * i], far_node = i;  // the +x end, away from the contact
    if (d.at(&X[3 * i]) < gap) {
      EXPECT_GE(u[3 * i + 2], -1e-12) << "contact node " << i << " still approaches";
    }
  }
  EXPECT_LT(largest_strain_rate(std::vector<double>(X.begin(), X.begin() + 180), du), 1e-12);
  EXPECT_LT(u[3 * far_node + 2], 0.0) << "the cell pivots on its contact: its other end still sinks";
  // The smallest translation along the wall normal that stops every contact node.
  double lift = 0;
  for (std::size_t i = 0; i < 60; ++i)
    if (d.at(&X[3 * i]) < gap) lift = std::max(lift, -before[3 * i + 2]);
  EXPECT_LE(energy, 60 * lift * lift * (1 + 1e-9));
  for (std::size_t i = 180; i < X.size(); ++i) EXPECT_EQ(u[i], before[i]) << "cells 1 and 2 need no hold";
}

// The one-step response of a smooth force field (the direct forcing of a held cell): a lone node
// has g = (sum_r phi(r)^2)^3 = (3/8)^3 at any offset (both 4-point kernels); a node inside a square
// sheet of nodes 1 dx apart has g = 3/8 (in the sheet the kernels add up to one, across it
// sum phi^2 = 3/8); two cells are summed apart.
// Kills (checked): the density taken over all cells together (the lone node sees the sheet).
TEST(GramRowSums, LoneNodeAndSheetOfNodes) {
  for (plexus::DeltaKernel k : {plexus::DeltaKernel::Cosine4, plexus::DeltaKernel::Peskin4}) {
    std::vector<double> X{3.3, 4.71, 2.05};  // cell 0: a lone node, next to cell 1
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 9; ++i) X.insert(X.end(), {1.25 + i, 2.6 + j, 4.4});  // cell 1: a sheet
    const std::size_t cells[2] = {1, 81};
    const std::vector<double> g = gram_row_sums(k, X, cells);
    EXPECT_NEAR(g[0], 0.375 * 0.375 * 0.375, 1e-12);
    EXPECT_NEAR(g[1 + 4 + 9 * 4], 0.375, 1e-12) << "the sheet's middle node";
  }
}

// A point is in a solid when its nearest cell centre is solid or beyond a wall face.
// Kills: rounding by truncation instead of to the nearest cell; wall faces not counted.
TEST(PointsInSolid, CountsNodesInPillarsAndBeyondWalls) {
  const Pillar p{10, 10, 3};
  const Geometry g = pillar_channel({20, 20, 6}, std::span<const Pillar>(&p, 1), false, periodic_ends());
  const std::vector<double> fluid_points{10, 5.6, 2, 2, 2, -0.4, 0.3, 19.4, 5.4, 5, 10, 3, 12.7, 11, 2};
  EXPECT_EQ(points_in_solid(g, fluid_points), 0u);
  const std::vector<double> solid_points{10, 10, 2, 10, 7.6, 2, 2, 2, -0.6, 2, 19.6, 2, 3, 3, 5.7};
  EXPECT_EQ(points_in_solid(g, solid_points), 5u);
}

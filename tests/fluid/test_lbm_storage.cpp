// The brick storage (lbm_solver.cpp): bricks along x, y or z hold the same cells in different
// slots, with different ghosts, wrapped rows and link copies, but every cell computes the same
// operations on the same numbers — the fields agree to round-off (mostly bit for bit; the
// compiler may fuse a multiply and an add differently in the kernel of each axis, a few ulp
// after 40 steps; a wrong slot or link is an error of order u). Scenes with every boundary kind,
// periodic faces across and along the brick axis, box sizes that are not multiples of a brick,
// an obstacle, a body force and a point force, on both AA parities.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "test_lbm_scenes.hpp"

namespace plexus::fluid {
namespace {

using testing::box;
using testing::periodic;

// Inlet on XMin, outlet on XMax, a moving lid on ZMax, periodic y, a sphere in the way.
Geometry inlet_scene() {
  const int nx = 21, ny = 13, nz = 11;
  Geometry g = box(nx, ny, nz);
  periodic(g, 1);
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x)
        if (std::hypot(x - 9.0, y - 6.0, z - 5.0) < 3.2) g.solid[g.index(x, y, z)] = 1;
  g.face(Face::XMin).kind = BoundaryKind::VelocityInlet;
  g.face(Face::XMin).peak_velocity = 0.02;
  g.face(Face::XMax).kind = BoundaryKind::Outlet;
  g.face(Face::ZMax).kind = BoundaryKind::MovingWall;
  g.face(Face::ZMax).wall_velocity = {0.01, 0.005, 0};
  g.inlet_profile.resize(static_cast<std::size_t>(ny) * nz);
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y) g.inlet_profile[y + ny * z] = 4 * (z + 0.5) / nz * (1 - (z + 0.5) / nz);
  return g;
}

// Periodic x and z, walls in y, pillars along z: the periodic copies run along every axis.
Geometry periodic_scene() {
  const int nx = 19, ny = 10, nz = 9;
  Geometry g = box(nx, ny, nz);
  periodic(g, 0);
  periodic(g, 2);
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x)
        if (std::hypot(x - 5.0, y - 4.0) < 2.5 || std::hypot(x - 14.0, y - 6.0) < 2.0) g.solid[g.index(x, y, z)] = 1;
  return g;
}

struct Fields {
  std::vector<double> u, rho;
  double mass;
  std::size_t stored;
};

Fields run(const Geometry& geo, LatticeKind lattice, Collision collision, int axis, int steps) {
  FluidParams p;
  p.lattice = lattice;
  p.collision = collision;
  p.tau = 0.7;
  p.body_force = {2e-6, 0, 1e-6};
  p.brick_axis = axis;
  auto s = make_solver(geo, p);
  const std::int32_t pushed = s->fluid_index()[geo.index(1, 1, 2)];
  EXPECT_GE(pushed, 0);
  for (int t = 0; t < steps; ++t) {
    s->force_field().add(pushed, 1e-4, -2e-4, 5e-5);
    s->step();
    s->force_field().clear();
  }
  return {s->velocity_field(), s->density_field(), s->total_mass(), s->populations().size()};
}

void expect_same_on_every_axis(const Geometry& geo, const char* scene) {
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27})
    for (Collision collision : {Collision::BGK, Collision::TRT})
      for (int steps : {40, 41}) {
        const Fields x = run(geo, lattice, collision, 0, steps);
        double peak = 0;
        for (double v : x.u) peak = std::max(peak, std::abs(v));
        ASSERT_GT(peak, 1e-5) << scene;  // the flow moved
        for (int axis : {1, 2}) {
          const Fields other = run(geo, lattice, collision, axis, steps);
          const std::string what = std::string(scene) + (lattice == LatticeKind::D3Q19 ? " D3Q19" : " D3Q27") +
                                   (collision == Collision::BGK ? " BGK" : " TRT") + " axis " +
                                   std::to_string(axis) + " steps " + std::to_string(steps);
          ASSERT_EQ(other.u.size(), x.u.size());
          double worst_u = 0, worst_rho = 0;
          for (std::size_t k = 0; k < x.u.size(); ++k) worst_u = std::max(worst_u, std::abs(other.u[k] - x.u[k]));
          for (std::size_t k = 0; k < x.rho.size(); ++k)
            worst_rho = std::max(worst_rho, std::abs(other.rho[k] - x.rho[k]));
          EXPECT_LT(worst_u, 1e-13 * peak) << what;
          EXPECT_LT(worst_rho, 1e-13) << what;
          EXPECT_NEAR(other.mass, x.mass, 1e-12 * x.mass) << what;  // summed in another order
        }
      }
}

TEST(LbmStorage, BricksAlongAnyAxisGiveTheSameFields) {
  expect_same_on_every_axis(inlet_scene(), "inlet scene");
  expect_same_on_every_axis(periodic_scene(), "periodic scene");
}

// Left to choose, the solver stores bricks along the axis needing fewest: for pillars along z,
// z (a pillar's inside is a solid column, only a ring of ghosts around it is stored).
TEST(LbmStorage, ChoosesTheAxisStoringFewestCells) {
  const int n = 48;
  Geometry geo = box(n, n, n);
  periodic(geo, 2);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        if (std::hypot(x - 24.0, y - 24.0) < 15) geo.solid[geo.index(x, y, z)] = 1;
  std::size_t stored[3];
  for (int axis = 0; axis < 3; ++axis) {
    FluidParams p;
    p.lattice = LatticeKind::D3Q19;
    p.brick_axis = axis;
    stored[axis] = make_solver(geo, p)->populations().size();
  }
  FluidParams p;
  p.lattice = LatticeKind::D3Q19;
  EXPECT_EQ(make_solver(geo, p)->populations().size(), stored[2]);
  // Along x (or y) nearly every row crosses the pillar with fluid on both sides: every brick is
  // stored. Along z, a column is fluid or solid, and only a ring of solid columns one cell wide
  // and the walls' ghosts are stored besides the fluid (and two ghost bricks per column).
  EXPECT_LT(double(stored[2]), 0.85 * double(stored[0]));
  EXPECT_EQ(stored[1], stored[0]);  // x and y are alike for this geometry
}

TEST(LbmStorage, RefusesABrickAxisThatIsNoAxis) {
  FluidParams p;
  p.brick_axis = 3;
  try {
    make_solver(box(8, 8, 8), p);
    FAIL() << "brick axis 3 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("brick axis 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace plexus::fluid

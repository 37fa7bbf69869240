// Conservation, flux balance, parameter checks, the instability detector and checkpoints.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "test_lbm_scenes.hpp"

namespace plexus::fluid {
namespace {

using testing::box;
using testing::periodic;
using testing::run_to_steady;

// A closed 3-D box with an internal obstacle, a moving lid, a body force and an IBM-like
// point force: the sum of the populations stays the same to round-off.
TEST(LbmConservation, MassIsConservedWithClosedWalls) {
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27}) {
    for (Collision collision : {Collision::BGK, Collision::TRT}) {
      Geometry geo = box(10, 9, 8);
      for (int z = 2; z < 5; ++z)
        for (int y = 3; y < 6; ++y) geo.solid[geo.index(4, y, z)] = 1;
      geo.face(Face::ZMax).kind = BoundaryKind::MovingWall;
      geo.face(Face::ZMax).wall_velocity = {0.03, 0.01, 0};
      FluidParams p;
      p.lattice = lattice;
      p.collision = collision;
      p.tau = 0.7;
      p.body_force = {1e-5, -2e-5, 0};
      auto s = make_solver(geo, p);
      const std::int32_t pushed = s->fluid_index()[geo.index(7, 1, 0)];
      const double m0 = s->total_mass();
      for (int t = 0; t < 300; ++t) {
        s->force_field().add(pushed, 1e-4, 0, 2e-4);
        s->step();
        s->force_field().clear();
      }
      // Round-off: a few ulp of the mass per step (sum of the weights, of the forcing terms).
      EXPECT_NEAR(s->total_mass(), m0, 300 * 1e-15 * m0);
      EXPECT_GT(std::abs(s->velocity(pushed)[0]), 1e-5);  // the flow did move
    }
  }
}

// Pillars between a velocity inlet and an outlet: at steady state the flow rate through the
// outlet plane equals the one the inlet prescribes (sum of peak * profile over the plane).
// Couette flow between walls moving at -U (ZMin) and +U (ZMax), x and y periodic, with a
// point-force pair placed point-symmetrically about the channel centre (x, z) = (3.5, 7.5) —
// the forces a neutrally placed capsule exerts. The flow is odd under that point reflection:
// u(x, y, z) = -u(7 - x, y, 15 - z) to round-off at every step and the total x momentum is
// zero, at tau = 0.8 and 1 (a wall correction not antisymmetric between the walls, or one that
// depends on tau through the local density, makes a neutrally placed capsule drift).
TEST(LbmConservation, CouetteWithSymmetricForcesKeepsZeroNetMomentum) {
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27})
    for (Collision collision : {Collision::BGK, Collision::TRT})
      for (double tau : {0.8, 1.0}) {
        SCOPED_TRACE(::testing::Message() << (lattice == LatticeKind::D3Q19 ? "D3Q19" : "D3Q27")
                                        << (collision == Collision::BGK ? " BGK" : " TRT") << " tau " << tau);
        const int nx = 8, ny = 4, nz = 16;
        const double u_wall = 0.02;
        Geometry geo = box(nx, ny, nz);
        periodic(geo, 0);
        periodic(geo, 1);
        geo.face(Face::ZMin).kind = geo.face(Face::ZMax).kind = BoundaryKind::MovingWall;
        geo.face(Face::ZMin).wall_velocity = {-u_wall, 0, 0};
        geo.face(Face::ZMax).wall_velocity = {u_wall, 0, 0};
        FluidParams p;
        p.lattice = lattice;
        p.collision = collision;
        p.tau = tau;
        auto s = make_solver(geo, p);
        const std::int32_t a = s->fluid_index()[geo.index(3, 2, 6)], b = s->fluid_index()[geo.index(4, 2, 9)];
        for (int t = 0; t < 300; ++t) {
          s->force_field().add(a, 1e-4, 0, 2e-5);
          s->force_field().add(b, -1e-4, 0, -2e-5);
          s->step();
          s->force_field().clear();
        }
        const std::vector<double> u = s->velocity_field(), rho = s->density_field();
        double defect = 0, u_max = 0, momentum = 0;
        for (int z = 0; z < nz; ++z)
          for (int y = 0; y < ny; ++y)
            for (int x = 0; x < nx; ++x) {
              const std::size_t k = geo.index(x, y, z), m = geo.index(nx - 1 - x, y, nz - 1 - z);
              for (int c : {0, 2}) defect = std::max(defect, std::abs(u[3 * k + c] + u[3 * m + c]));
              u_max = std::max(u_max, std::abs(u[3 * k]));
              momentum += rho[k] * u[3 * k];
            }
        EXPECT_GT(u_max, 0.5 * u_wall);  // the shear has reached the walls' layers
        EXPECT_LT(defect, 1e-14);
        EXPECT_LT(std::abs(momentum), 1e-13);
      }
}

TEST(LbmConservation, InletFlowRateEqualsOutletFlowRateAtSteadyState) {
  const int nx = 40, ny = 16;
  Geometry geo = box(nx, ny, 1);
  periodic(geo, 2);
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      const double d1 = std::hypot(x - 14.0, y - 5.0), d2 = std::hypot(x - 24.0, y - 11.0);
      if (d1 < 3 || d2 < 3) geo.solid[geo.index(x, y, 0)] = 1;
    }
  geo.face(Face::XMin).kind = BoundaryKind::VelocityInlet;
  geo.face(Face::XMin).peak_velocity = 0.03;
  geo.face(Face::XMax).kind = BoundaryKind::Outlet;
  geo.inlet_profile.resize(ny);
  double inflow = 0;
  for (int y = 0; y < ny; ++y) {
    const double s = (y + 0.5) / ny;
    geo.inlet_profile[y] = 4 * s * (1 - s);
    inflow += 0.03 * geo.inlet_profile[y];
  }
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27}) {
    FluidParams p;
    p.lattice = lattice;
    p.collision = Collision::TRT;
    p.tau = 0.8;
    auto s = make_solver(geo, p);
    run_to_steady(*s, 1e-9, 60000);
    // Steady to 1e-9 per 200 steps: the fluxes of all planes agree to well below 1e-6. The
    // inlet's links into the wall corners are walls: 1/6 (D3Q19) or 2/9 (D3Q27) of the
    // inflow of the two wall-side cells is not injected, 0.4-0.5 % of the profile's sum.
    const double outflow = s->flow_rate(nx - 1);
    for (int x : {0, 13, 20}) EXPECT_NEAR(s->flow_rate(x), outflow, 1e-6 * inflow) << "x = " << x;
    EXPECT_NEAR(outflow, inflow, 0.006 * inflow);
  }
}

TEST(LbmParameters, RefusesTauAtOrBelowOneHalf) {
  Geometry geo = box(4, 4, 4);
  FluidParams p;
  p.tau = 0.5;
  try {
    make_solver(geo, p);
    FAIL() << "tau = 0.5 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tau = 0.5"), std::string::npos) << e.what();
    EXPECT_NE(e.fix().find("viscosity"), std::string::npos) << e.fix();
  }
}

TEST(LbmParameters, RefusesWallAndInletVelocitiesAboveTheMachLimit) {
  Geometry geo = box(4, 4, 1);
  periodic(geo, 2);
  geo.face(Face::YMax).kind = BoundaryKind::MovingWall;
  geo.face(Face::YMax).wall_velocity = {0.1, 0, 0};  // Mach 0.17 > 0.1
  FluidParams p;
  try {
    make_solver(geo, p);
    FAIL() << "Mach 0.17 wall accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("Mach 0.173205"), std::string::npos) << e.what();
    EXPECT_NE(e.fix().find("lower the velocity"), std::string::npos) << e.fix();
  }
  geo.face(Face::YMax).kind = BoundaryKind::Wall;
  geo.face(Face::XMin).kind = BoundaryKind::VelocityInlet;
  geo.face(Face::XMin).peak_velocity = 0.2;
  geo.face(Face::XMax).kind = BoundaryKind::Outlet;
  geo.inlet_profile.assign(4, 1.0);
  EXPECT_THROW(make_solver(geo, p), Error);
  geo.face(Face::XMin).peak_velocity = 0.05;  // Mach 0.087: accepted
  EXPECT_NO_THROW(make_solver(geo, p));
}

// A channel at tau = 0.51 driven hard enough for a Poiseuille peak of Mach 10: the detector
// fires once the free acceleration of the core passes the limit, naming the step and cell.
TEST(LbmStability, DetectorNamesStepAndCellOfAnUnstableRun) {
  const int ny = 16;
  Geometry geo = box(1, ny, 1);
  periodic(geo, 0);
  periodic(geo, 2);
  FluidParams p;
  p.tau = 0.51;
  p.body_force = {2e-3, 0, 0};
  auto s = make_solver(geo, p);
  std::optional<Instability> found;
  for (int t = 0; t < 2000 && !found; ++t) {
    s->step();
    found = s->check_stability();
  }
  ASSERT_TRUE(found.has_value());
  // Before the walls are felt the centre accelerates freely, u = g t: Mach 0.1 at t ~ 29.
  EXPECT_GE(found->step, 25);
  EXPECT_LE(found->step, 40);
  // The named cell is the worst one: its Mach number is the reported value, above the limit.
  const std::int32_t cell = s->fluid_index()[geo.index(found->cell[0], found->cell[1], found->cell[2])];
  ASSERT_GE(cell, 0);
  EXPECT_DOUBLE_EQ(std::abs(s->velocity(cell)[0]) / std::sqrt(1.0 / 3), found->value);
  EXPECT_GT(found->value, p.mach_limit);
  const std::string msg = found->message();
  EXPECT_NE(msg.find("step " + std::to_string(found->step)), std::string::npos) << msg;
  EXPECT_NE(msg.find("raise tau"), std::string::npos) << msg;

  // A NaN anywhere is reported as such.
  auto t = make_solver(geo, FluidParams{});
  EXPECT_FALSE(t->check_stability().has_value());
  t->set_equilibrium(t->fluid_index()[geo.index(0, 5, 0)], std::numeric_limits<double>::quiet_NaN(), {0, 0, 0});
  const std::optional<Instability> nan = t->check_stability();
  ASSERT_TRUE(nan.has_value());
  EXPECT_EQ(nan->cell[1], 5);
  EXPECT_NE(nan->cause.find("NaN"), std::string::npos);
}

// Restoring the raw populations at an odd step (AA parity) continues bit for bit.
TEST(LbmCheckpoint, RestoreContinuesBitExactly) {
  Geometry geo = box(6, 5, 4);
  periodic(geo, 0);
  geo.solid[geo.index(2, 2, 2)] = 1;
  FluidParams p;
  p.collision = Collision::TRT;
  p.body_force = {1e-4, 0, 0};
  auto a = make_solver(geo, p);
  for (int t = 0; t < 7; ++t) a->step();
  const std::vector<double> saved(a->populations().begin(), a->populations().end());
  auto b = make_solver(geo, p);
  b->restore(saved, a->steps_done());
  for (int t = 0; t < 6; ++t) {
    a->step();
    b->step();
  }
  ASSERT_EQ(a->steps_done(), b->steps_done());
  const auto fa = a->populations(), fb = b->populations();
  for (std::size_t k = 0; k < fa.size(); ++k) ASSERT_EQ(fa[k], fb[k]) << k;
  EXPECT_THROW(b->restore(std::vector<double>(3), 0), Error);
}

// The dense fields put fluid cells where the geometry has them and zero in solid cells.
TEST(LbmFields, DenseFieldsAreZeroInSolidCells) {
  Geometry geo = box(4, 4, 4);
  geo.solid[geo.index(1, 2, 3)] = 1;
  auto s = make_solver(geo, FluidParams{});
  EXPECT_EQ(s->fluid_cells(), 63u);
  EXPECT_EQ(s->fluid_index()[geo.index(1, 2, 3)], -1);
  const std::int32_t c = s->fluid_index()[geo.index(3, 1, 2)];
  EXPECT_EQ(s->coordinates(c), (std::array<int, 3>{3, 1, 2}));
  s->set_equilibrium(c, 1.0, {0.01, 0.02, -0.03});
  const std::vector<double> u = s->velocity_field(), rho = s->density_field();
  EXPECT_DOUBLE_EQ(rho[geo.index(1, 2, 3)], 0.0);
  EXPECT_DOUBLE_EQ(rho[geo.index(0, 0, 0)], 1.0);
  EXPECT_NEAR(u[3 * geo.index(3, 1, 2) + 2], -0.03, 1e-15);
}

}  // namespace
}  // namespace plexus::fluid

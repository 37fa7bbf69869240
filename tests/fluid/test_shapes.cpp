// Analytic domains (shapes.hpp): faces, cell counts and fluid fractions against the geometry,
// and the face / connectivity checks.
#include <gtest/gtest.h>

#include <cmath>

#include "plexus/common/error.hpp"
#include "plexus/fluid/shapes.hpp"

namespace plexus::fluid {
namespace {

bool all_faces(const Geometry& g, std::initializer_list<Face> faces, BoundaryKind kind) {
  for (Face f : faces)
    if (g.face(f).kind != kind) return false;
  return true;
}

TEST(Shapes, PlateChannelHasWallFacesAndNoSolidCells) {
  const Geometry g = plate_channel({10, 6, 8}, Axis::Z, inlet_outlet_ends(0.02));
  EXPECT_EQ(g.fluid_count(), 10u * 6u * 8u);
  EXPECT_TRUE(all_faces(g, {Face::ZMin, Face::ZMax}, BoundaryKind::Wall));
  EXPECT_TRUE(all_faces(g, {Face::YMin, Face::YMax}, BoundaryKind::Periodic));
  EXPECT_EQ(g.face(Face::XMin).kind, BoundaryKind::VelocityInlet);
  EXPECT_EQ(g.face(Face::XMin).peak_velocity, 0.02);
  EXPECT_EQ(g.face(Face::XMax).kind, BoundaryKind::Outlet);
  EXPECT_EQ(g.inlet_profile.size(), 6u * 8u);

  const Geometry h = plate_channel({10, 6, 8}, Axis::Y, periodic_ends());
  EXPECT_TRUE(all_faces(h, {Face::YMin, Face::YMax}, BoundaryKind::Wall));
  EXPECT_TRUE(all_faces(h, {Face::XMin, Face::XMax, Face::ZMin, Face::ZMax}, BoundaryKind::Periodic));
  EXPECT_TRUE(h.inlet_profile.empty());
  EXPECT_THROW(plate_channel({10, 6, 8}, Axis::X, periodic_ends()), Error);
}

TEST(Shapes, DuctAndBox) {
  const Geometry d = rectangular_duct({12, 5, 7}, periodic_ends());
  EXPECT_TRUE(all_faces(d, {Face::YMin, Face::YMax, Face::ZMin, Face::ZMax}, BoundaryKind::Wall));
  EXPECT_EQ(d.fluid_fraction(), 1.0);
  const Geometry b = closed_box({4, 5, 6});
  EXPECT_TRUE(all_faces(b, {Face::XMin, Face::XMax, Face::YMin, Face::YMax, Face::ZMin, Face::ZMax}, BoundaryKind::Wall));
  EXPECT_EQ(b.cell_count(), 120u);
  EXPECT_THROW(closed_box({4, 0, 6}), Error);
}

// Lattice points inside a circle of radius r (Gauss's circle problem): N(3) = 29, N(5) = 81, N(10) = 317.
TEST(Shapes, PillarIsTheDiscOfLatticePoints) {
  for (auto [r, points] : {std::pair{3.0, 29}, std::pair{5.0, 81}, std::pair{10.0, 317}}) {
    const Pillar p{20.0, 15.0, r};
    const Geometry g = pillar_channel({40, 30, 3}, std::span(&p, 1), false, periodic_ends());
    EXPECT_EQ(g.cell_count() - g.fluid_count(), std::size_t(3 * points)) << r;
    EXPECT_TRUE(g.is_solid(20, 15, 1));
    EXPECT_TRUE(all_faces(g, {Face::YMin, Face::YMax, Face::ZMin, Face::ZMax}, BoundaryKind::Wall));
  }
}

TEST(Shapes, PillarWrapsAcrossPeriodicSeams) {
  const Pillar p{0.0, 0.0, 5.0};  // centred on the corner: four quarters in four corners
  const Geometry g = pillar_channel({30, 30, 2}, std::span(&p, 1), true, periodic_ends());
  EXPECT_EQ(g.cell_count() - g.fluid_count(), std::size_t(2 * 81));
  EXPECT_TRUE(g.is_solid(29, 29, 0));
  EXPECT_TRUE(all_faces(g, {Face::YMin, Face::YMax}, BoundaryKind::Periodic));
}

TEST(Shapes, StaggeredArrayFluidFraction) {
  const auto pillars = staggered_pillars(4, 3, 20.0, 20.0, 5.0, 10.0, 10.0);
  ASSERT_EQ(pillars.size(), 12u);
  EXPECT_EQ(pillars[3].x, 30.0);  // second column, shifted by half a pitch
  EXPECT_EQ(pillars[3].y, 20.0);
  // Periodic in x and y: 12 whole discs of 81 lattice points in an 80 x 60 section.
  const Geometry g = pillar_channel({80, 60, 4}, pillars, true, periodic_ends());
  EXPECT_NEAR(g.fluid_fraction(), 1.0 - 12.0 * 81.0 / (80.0 * 60.0), 1e-15);
  // The disc area pi r^2 = 78.5 against 81 lattice points: the staircase error is below 4 %.
  EXPECT_NEAR(g.fluid_fraction(), 1.0 - 12.0 * std::numbers::pi * 25.0 / 4800.0, 0.04 * 12.0 * 78.54 / 4800.0);
  EXPECT_TRUE(inlet_reaches_outlet(g));
  EXPECT_THROW(staggered_pillars(0, 3, 20.0, 20.0, 5.0, 10.0, 10.0), Error);
}

TEST(Shapes, ConnectivityThroughFaceNeighboursAndPeriodicSeams) {
  // A column of pillars closing the channel: no path from x = 0 to x = nx - 1.
  std::vector<Pillar> wall;
  for (int y = 0; y < 20; y += 2) wall.push_back({15.0, double(y), 1.5});
  const Geometry closed = pillar_channel({30, 20, 2}, wall, true, periodic_ends());
  EXPECT_FALSE(inlet_reaches_outlet(closed));

  // A slab across the channel with its only gap at the periodic seam in y.
  Geometry g = rectangular_duct({20, 10, 3}, periodic_ends());
  g.face(Face::YMin).kind = g.face(Face::YMax).kind = BoundaryKind::Periodic;
  for (int z = 0; z < 3; ++z)
    for (int y = 1; y < 10; ++y) g.solid[g.index(10, y, z)] = 1;
  EXPECT_TRUE(inlet_reaches_outlet(g));
  g.solid[g.index(10, 0, 0)] = g.solid[g.index(10, 0, 1)] = g.solid[g.index(10, 0, 2)] = 1;
  EXPECT_FALSE(inlet_reaches_outlet(g));
  // A diagonal-only passage is closed: fluid at (10, 0) and (11, 1) only meet at a corner.
  g.solid[g.index(10, 0, 1)] = 0;
  g.solid[g.index(11, 0, 1)] = 1;
  g.solid[g.index(9, 0, 1)] = 1;
  EXPECT_FALSE(inlet_reaches_outlet(g));
}

TEST(Shapes, FaceChecks) {
  Geometry g = rectangular_duct({4, 4, 4}, periodic_ends());
  EXPECT_NO_THROW(check_faces(g));
  g.face(Face::YMin).kind = BoundaryKind::Periodic;
  EXPECT_THROW(check_faces(g), Error);
  g.face(Face::YMin).kind = BoundaryKind::VelocityInlet;
  EXPECT_THROW(check_faces(g), Error);
  g.face(Face::YMin).kind = BoundaryKind::Wall;
  g.face(Face::XMin).kind = BoundaryKind::Outlet;
  EXPECT_THROW(check_faces(g), Error);
  g.face(Face::XMin).kind = BoundaryKind::Wall;
  g.solid.pop_back();
  EXPECT_THROW(check_faces(g), Error);
}

}  // namespace
}  // namespace plexus::fluid

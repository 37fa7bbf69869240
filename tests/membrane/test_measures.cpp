// Integral measures against closed-form values: exact on polyhedra, converging at second order on
// meshes of curved shapes (each subdivision halves the edge length h; errors ~ h^2).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "plexus/common/error.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/measures.hpp"

namespace plexus::membrane {
namespace {

using std::numbers::pi;

double order(double coarse_error, double fine_error) { return std::log2(coarse_error / fine_error); }

// Unit cube [0, 1]^3, vertex index x + 2y + 4z, two triangles per face, outward.
Mesh unit_cube() {
  Mesh mesh;
  mesh.vertices.resize(3, 8);
  for (int v = 0; v < 8; ++v) mesh.vertices.col(v) = Vec3(v & 1, (v >> 1) & 1, (v >> 2) & 1);
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                    {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return mesh;
}

// Ellipsoid with semi-axes a along x, b along y, c along z.
Mesh ellipsoid(int subdivisions, const Vec3& semi_axes) {
  Mesh mesh = icosphere(subdivisions, 1.0);
  mesh.vertices = semi_axes.asDiagonal() * mesh.vertices;
  return mesh;
}

const Eigen::Matrix3d kRotation = Eigen::AngleAxisd(1.1, Vec3(0.3, -1, 2).normalized()).toRotationMatrix();

TEST(Measures, CubeIsExact) {
  Mesh cube = unit_cube();
  transform(cube, kRotation, Vec3(3, -2, 7), 2.0);
  EXPECT_NEAR(volume(cube), 8.0, 1e-13);
  EXPECT_NEAR(area(cube), 24.0, 1e-13);
  EXPECT_LT((centroid(cube) - (kRotation * Vec3(1, 1, 1) + Vec3(3, -2, 7))).norm(), 1e-13);
  // Solid cube of side 2: covariance diag(1/3), the ellipsoid with a^2/5 = 1/3.
  EXPECT_LT((inertia_ellipsoid(cube).semi_axes - Vec3::Constant(std::sqrt(5.0 / 3.0))).norm(), 1e-12);
}

TEST(Measures, CubeSectionsAreExact) {
  const Mesh cube = unit_cube();
  EXPECT_NEAR(cross_section_area(cube, Vec3(0.5, 0.5, 0.5), Vec3(1, 0, 0)), 1.0, 1e-15);
  // Through two opposite edges (four nodes on the plane): a 1 x sqrt(2) rectangle.
  EXPECT_NEAR(cross_section_area(cube, Vec3(0, 0, 0), Vec3(1, -1, 0)), std::sqrt(2.0), 1e-15);
  // Normal (1,1,1) through the centre: the regular hexagon of side sqrt(2)/2, area 3 sqrt(3)/4.
  const auto loops = cross_section(cube, Vec3(0.5, 0.5, 0.5), Vec3(2, 2, 2));
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 12u);  // on the 6 cube edges and the 6 face diagonals
  EXPECT_NEAR(cross_section_area(cube, Vec3(0.5, 0.5, 0.5), Vec3(1, 1, 1)), 3 * std::sqrt(3.0) / 4, 1e-15);
  // A face on the plane: nodes on the plane count as above, the section is the limit from below.
  EXPECT_NEAR(cross_section_area(cube, Vec3(0, 0, 1), Vec3(0, 0, 1)), 1.0, 1e-15);
  EXPECT_EQ(cross_section_area(cube, Vec3(0, 0, 0), Vec3(0, 0, 1)), 0.0);
  // The sign of the normal does not change the area.
  EXPECT_NEAR(cross_section_area(cube, Vec3(0.2, 0.2, 0.2), Vec3(0, -1, 0)), 1.0, 1e-15);
  EXPECT_TRUE(cross_section(cube, Vec3(0, 0, 2), Vec3(0, 0, 1)).empty());
  EXPECT_THROW(cross_section_area(cube, Vec3(0, 0, 0), Vec3::Zero()), Error);
}

TEST(Measures, SphereVolumeAndAreaConvergeAtSecondOrder) {
  const double r = 4e-6;
  double volume_error[6], area_error[6];
  for (int n = 1; n <= 5; ++n) {
    const Mesh mesh = icosphere(n, r);
    volume_error[n] = std::abs(volume(mesh) / (4.0 / 3.0 * pi * r * r * r) - 1);
    area_error[n] = std::abs(area(mesh) / (4 * pi * r * r) - 1);
  }
  for (int n = 3; n <= 5; ++n) {
    EXPECT_NEAR(order(volume_error[n - 1], volume_error[n]), 2.0, 0.1) << "subdivisions " << n;
    EXPECT_NEAR(order(area_error[n - 1], area_error[n]), 2.0, 0.1) << "subdivisions " << n;
  }
  EXPECT_LT(volume_error[5], 1e-3);
  EXPECT_LT(area_error[5], 1e-3);
}

TEST(Measures, CentroidIsTheCentreOfVolumeNotOfNodes) {
  // A cube with one face split into many triangles: the node average moves, the centroid does not.
  Mesh cube = unit_cube();
  const int centre = cube.vertex_count();
  cube.vertices.conservativeResize(3, centre + 1);
  cube.vertices.col(centre) = Vec3(0.5, 0.5, 1.0);
  cube.triangles[2] = {4, 5, centre};
  cube.triangles[3] = {5, 7, centre};
  cube.triangles.push_back({7, 6, centre});
  cube.triangles.push_back({6, 4, centre});
  EXPECT_LT((centroid(cube) - Vec3(0.5, 0.5, 0.5)).norm(), 1e-15);
  EXPECT_GT((cube.vertices.rowwise().mean() - Vec3(0.5, 0.5, 0.5)).norm(), 0.01);
}

TEST(Measures, InertiaEllipsoidRecoversAPlacedEllipsoid) {
  const Vec3 semi(5e-6, 3e-6, 1.5e-6), t(40e-6, 12e-6, -8e-6);
  double error[6];
  for (int n = 3; n <= 5; ++n) {
    Mesh mesh = ellipsoid(n, semi);
    transform(mesh, kRotation, t);
    EXPECT_LT((centroid(mesh) - t).norm(), 1e-12 * semi[0]);  // central symmetry of the mesh
    const Ellipsoid e = inertia_ellipsoid(mesh);
    error[n] = (e.semi_axes.array() / semi.array() - 1).abs().maxCoeff();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(std::abs(e.axes.col(i).dot(kRotation.col(i))), 1.0, 1e-9);
    EXPECT_NEAR(e.axes.determinant(), 1.0, 1e-12);
  }
  EXPECT_NEAR(order(error[4], error[5]), 2.0, 0.2);
  EXPECT_LT(error[4], 2e-3);  // 2562 nodes
}

TEST(Measures, TaylorDeformationOfSphereAndEllipsoid) {
  // The icosphere's second moments are isotropic (icosahedral symmetry), and an ellipsoid mesh is
  // its affine image: D is exact at any resolution, not only in the limit.
  const Mesh sphere = icosphere(3, 3e-6);
  for (int axis = 0; axis < 3; ++axis) EXPECT_LT(taylor_deformation(sphere, axis), 1e-12);

  const double a = 4e-6, b = 2e-6, c = 1e-6;
  const Mesh aligned = ellipsoid(3, Vec3(a, b, c));
  EXPECT_NEAR(taylor_deformation(aligned, 0), (b - c) / (b + c), 1e-12);
  EXPECT_NEAR(taylor_deformation(aligned, 1), (a - c) / (a + c), 1e-12);
  EXPECT_NEAR(taylor_deformation(aligned, 2), (a - b) / (a + b), 1e-12);

  Mesh turned = aligned;  // in the viewing plane: unchanged
  transform(turned, Eigen::AngleAxisd(0.4, Vec3::UnitZ()).toRotationMatrix(), Vec3(1e-5, 0, 0));
  EXPECT_NEAR(taylor_deformation(turned, 2), (a - b) / (a + b), 1e-12);

  // Tilted by theta about y and seen along z: the projection has semi-axes
  // L = sqrt(a^2 cos^2 theta + c^2 sin^2 theta) along x and B = b along y.
  const double theta = 0.5;
  Mesh tilted = aligned;
  transform(tilted, Eigen::AngleAxisd(theta, Vec3::UnitY()).toRotationMatrix(), Vec3::Zero());
  const double L = std::hypot(a * std::cos(theta), c * std::sin(theta));
  EXPECT_NEAR(taylor_deformation(tilted, 2), (L - b) / (L + b), 1e-12);
  EXPECT_THROW(taylor_deformation(sphere, 3), Error);
}

TEST(Measures, SphereSectionsConvergeToTheDisc) {
  const double r = 3e-6, d = 0.6 * r;
  const Vec3 centre(2e-6, -1e-6, 5e-6), tilted = Vec3(1, 2, -0.5).normalized();
  double error[6], off_error[6];
  for (int n = 2; n <= 5; ++n) {
    Mesh mesh = icosphere(n, r);
    transform(mesh, kRotation, centre);
    error[n] = std::abs(cross_section_area(mesh, centre, Vec3::UnitY()) / (pi * r * r) - 1);
    // Off centre and tilted: the disc pi (r^2 - d^2).
    off_error[n] = std::abs(cross_section_area(mesh, centre + d * tilted, tilted) / (pi * (r * r - d * d)) - 1);
  }
  for (int n = 3; n <= 5; ++n) {
    EXPECT_NEAR(order(error[n - 1], error[n]), 2.0, 0.3) << "subdivisions " << n;
    EXPECT_NEAR(order(off_error[n - 1], off_error[n]), 2.0, 0.3) << "subdivisions " << n;
  }
  EXPECT_LT(error[5], 5e-4);
  EXPECT_LT(off_error[5], 1e-3);
}

TEST(Measures, SectionThroughARingOfNodesIsRobust) {
  // The equator nodes of the icosphere lie exactly on z = 0: the section there must agree with the
  // sections by planes an infinitesimal distance above and below.
  const double r = 3e-6;
  const Mesh mesh = icosphere(4, r);
  const auto loops = cross_section(mesh, Vec3::Zero(), Vec3::UnitZ());
  ASSERT_EQ(loops.size(), 1u);
  const double on = cross_section_area(mesh, Vec3::Zero(), Vec3::UnitZ());
  const double above = cross_section_area(mesh, Vec3(0, 0, 1e-9 * r), Vec3::UnitZ());
  const double below = cross_section_area(mesh, Vec3(0, 0, -1e-9 * r), Vec3::UnitZ());
  EXPECT_NEAR(on, above, 1e-6 * on);
  EXPECT_NEAR(on, below, 1e-6 * on);
  EXPECT_NEAR(on, pi * r * r, 2e-3 * pi * r * r);
}

TEST(Measures, EllipsoidSectionThroughTheCentre) {
  const double a = 4e-6, b = 2.5e-6, c = 1.2e-6;
  double error[6];
  for (int n = 3; n <= 5; ++n) {
    const Mesh mesh = ellipsoid(n, Vec3(a, b, c));
    error[n] = std::abs(cross_section_area(mesh, centroid(mesh), Vec3::UnitY()) / (pi * a * c) - 1);
  }
  EXPECT_NEAR(order(error[4], error[5]), 2.0, 0.5);
  EXPECT_LT(error[5], 1e-3);
}

TEST(Measures, EvansFungSectionAboveTheDimpleIsAnAnnulus) {
  // z(r) = (R0/2) sqrt(1 - rho^2) (C0 + C2 rho^2 + C4 rho^4) rises from 0.405 um at the centre to
  // 1.28 um and falls to 0 at the rim: the plane z = 0.8 um cuts a ring pi (r_out^2 - r_in^2).
  constexpr double R0 = 3.91e-6, C0 = 0.207161, C2 = 2.002558, C4 = -1.122762, h = 0.8e-6;
  const auto height = [&](double r) {
    const double rho2 = r * r / (R0 * R0);
    return 0.5 * R0 * std::sqrt(1 - rho2) * (C0 + C2 * rho2 + C4 * rho2 * rho2);
  };
  const auto crossing = [&](double lo, double hi) {  // bisection, height(lo) - h and height(hi) - h of opposite sign
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      ((height(mid) > h) == (height(lo) > h) ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  const double r_peak = 0.70 * R0, r_in = crossing(0, r_peak), r_out = crossing(r_peak, R0);
  const double exact = pi * (r_out * r_out - r_in * r_in);

  const Mesh mesh = evans_fung_rbc(5);
  const auto loops = cross_section(mesh, Vec3(0, 0, h), Vec3::UnitZ());
  EXPECT_EQ(loops.size(), 2u);
  EXPECT_NEAR(cross_section_area(mesh, Vec3(0, 0, h), Vec3::UnitZ()), exact, 2e-3 * exact);
}

TEST(Measures, EvansFungMeridionalSection) {
  // The seed's metric on the resting cell: the section by a plane through the axis,
  // 4 int_0^R0 z(r) dr = 2 R0^2 int_0^(pi/2) cos^2 t P(sin^2 t) dt with r = R0 sin t (Simpson).
  constexpr double R0 = 3.91e-6, C0 = 0.207161, C2 = 2.002558, C4 = -1.122762;
  const int panels = 2000;
  const double h = (pi / 2) / panels;
  double integral = 0;
  for (int i = 0; i <= panels; ++i) {
    const double t = i * h, rho2 = std::sin(t) * std::sin(t);
    const double w = (i == 0 || i == panels) ? 1 : (i % 2 ? 4 : 2);
    integral += w * std::cos(t) * std::cos(t) * (C0 + C2 * rho2 + C4 * rho2 * rho2);
  }
  const double exact = 2 * R0 * R0 * integral * h / 3;
  double error[6];
  for (int n = 3; n <= 5; ++n) {
    const Mesh mesh = evans_fung_rbc(n);
    error[n] = std::abs(cross_section_area(mesh, centroid(mesh), Vec3::UnitY()) / exact - 1);
  }
  EXPECT_NEAR(order(error[4], error[5]), 2.0, 0.3);
  EXPECT_LT(error[4], 3e-3);  // 2562 nodes
}

}  // namespace

// The seed's metric in the image plane: an ellipsoid with semi-axes a > b in x-y, turned by theta
// about z, cut through its centre by the x-y plane: the ellipse of area pi a b with its long axis
// at theta. The section polygon is inscribed in the ellipse (corners on it): its area falls short
// by ~ (pi^2/6)(h/r)^2 relative for an edge h, about 1e-3 on the 10242-node mesh (measured 2e-4,
// see the sphere above), and its second moments by the same order, symmetric about the axes up
// to the mesh's irregularity: the angle is held to 1e-3 rad. Kills: atan2(2 Ixy, Ixx - Iyy)
// without the factor 1/2 (angle 2 theta), the x-y moment sum with 2 py + qy -> py + qy (wrong
// Ixy), and not subtracting the section's own centroid (wrong angle off the origin).
TEST(Measures, XySectionOfATurnedEllipsoidHasItsAreaAndLongAxis) {
  const double a = 5e-6, b = 3e-6, c = 1.25e-6;
  for (const double theta : {0.0, 0.6, -1.2, 1.5}) {
    Mesh mesh = ellipsoid(5, Vec3(a, b, c));
    const Vec3 centre(20e-6, -7e-6, 3e-6);
    transform(mesh, Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix(), centre);
    const PlaneSection s = xy_section(mesh, centroid(mesh));
    EXPECT_NEAR(s.area / (pi * a * b), 1.0, 1e-3) << "theta " << theta;
    EXPECT_NEAR(s.long_axis_angle * pi / 180, theta, 1e-3) << "theta " << theta;
    // The same polygons as the section by cross_section_area with normal z.
    EXPECT_NEAR(s.area, cross_section_area(mesh, centroid(mesh), Vec3::UnitZ()), 1e-12 * s.area);
  }
}

// The angle is in (-90, 90]: an ellipse turned by 90 degrees reads 90 (not -90), one turned by
// 120 degrees reads -60; a plane that misses the cell gives 0, 0. Kills: dropping both the
// `angle <= -90` wrap and the rounding-noise guard on Ixy (a long axis along y reads -90; checked; either
// alone is caught by the other, so dropping one passes).
TEST(Measures, XySectionAngleIsInItsRange) {
  const double a = 5e-6, b = 3e-6, c = 1e-6;
  const auto angle = [&](double theta) {
    Mesh mesh = ellipsoid(4, Vec3(a, b, c));
    transform(mesh, Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix(), Vec3::Zero());
    return xy_section(mesh, Vec3::Zero()).long_axis_angle;
  };
  EXPECT_EQ(xy_section(ellipsoid(4, Vec3(b, a, c)), Vec3::Zero()).long_axis_angle, 90.0);  // along y
  EXPECT_NEAR(angle(pi / 2 - 0.01), 90.0 - 0.01 * 180 / pi, 0.1);
  EXPECT_NEAR(angle(2 * pi / 3), -60.0, 0.1);
  const PlaneSection miss = xy_section(ellipsoid(3, Vec3(a, b, c)), Vec3(0, 0, 2 * c));
  EXPECT_EQ(miss.area, 0.0);
  EXPECT_EQ(miss.long_axis_angle, 0.0);
}

}  // namespace plexus::membrane

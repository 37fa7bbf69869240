// Generated cell shapes against their analytic definitions (Evans & Fung 1972 for the human red
// cell; validation-data.md section 4), and rigid placement.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "plexus/common/error.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/measures.hpp"
#include "plexus/membrane/topology.hpp"

namespace plexus::membrane {
namespace {

using std::numbers::pi;

constexpr double R0 = 3.91e-6;
constexpr double C0 = 0.207161, C2 = 2.002558, C4 = -1.122762;

// Area and volume of the Evans-Fung surface of revolution by Simpson's rule in the polar angle t
// of the generating sphere (r = R0 sin t, z = (R0/2) cos t P(sin^2 t)): smooth integrands, 4000
// panels, quadrature error far below 1e-10.
struct Revolution {
  double area, volume;
};
Revolution evans_fung_by_quadrature() {
  const int panels = 4000;
  const double h = (pi / 2) / panels;
  double area = 0, volume = 0;
  for (int i = 0; i <= panels; ++i) {
    const double t = i * h, s = std::sin(t), c = std::cos(t), rho2 = s * s;
    const double P = C0 + C2 * rho2 + C4 * rho2 * rho2, dP = C2 + 2 * C4 * rho2;
    const double r = R0 * s, dr = R0 * c;
    const double z = 0.5 * R0 * c * P, dz = 0.5 * R0 * (-s * P + c * dP * 2 * s * c);
    const double w = (i == 0 || i == panels) ? 1 : (i % 2 ? 4 : 2);
    area += w * 2 * pi * r * std::hypot(dr, dz);  // both halves: times 2 below
    volume += w * 2 * pi * r * z * dr;
  }
  return {2 * area * h / 3, 2 * volume * h / 3};
}

double order(double coarse_error, double fine_error) { return std::log2(coarse_error / fine_error); }

TEST(Icosphere, NodeCountsAndRadius) {
  const int expected[] = {12, 42, 162, 642, 2562, 10242};
  for (int n = 0; n <= 5; ++n) {
    const Mesh mesh = icosphere(n, 2.5e-6);
    EXPECT_EQ(mesh.vertex_count(), expected[n]);
    EXPECT_EQ(mesh.triangle_count(), 2 * expected[n] - 4);
    EXPECT_NEAR((mesh.vertices.colwise().norm().array() / 2.5e-6 - 1).abs().maxCoeff(), 0.0, 1e-15);
  }
}

TEST(Icosphere, RefusesBadArguments) {
  EXPECT_THROW(icosphere(-1, 1.0), Error);
  EXPECT_THROW(icosphere(9, 1.0), Error);
  EXPECT_THROW(icosphere(2, 0.0), Error);
  EXPECT_THROW(icosphere(2, std::nan("")), Error);
}

TEST(EvansFung, QuadratureReproducesThePublishedAreaAndVolume) {
  // The reference used below is the formula itself; check it against the rounded published values.
  const Revolution exact = evans_fung_by_quadrature();
  EXPECT_NEAR(exact.area, 134.1e-12, 0.05e-12);
  EXPECT_NEAR(exact.volume, 94.1e-18, 0.05e-18);
}

TEST(EvansFung, AreaAndVolumeConvergeAtSecondOrder) {
  const Revolution exact = evans_fung_by_quadrature();
  double area_error[6], volume_error[6];
  for (int n = 2; n <= 5; ++n) {
    const Mesh mesh = evans_fung_rbc(n);
    ASSERT_NO_THROW(build_topology(mesh));
    area_error[n] = std::abs(area(mesh) / exact.area - 1);
    volume_error[n] = std::abs(volume(mesh) / exact.volume - 1);
  }
  // 2562 nodes: within 0.5 % of the published 134.1 um^2 and 94.1 um^3.
  EXPECT_NEAR(area(evans_fung_rbc(4)), 134.1e-12, 0.005 * 134.1e-12);
  EXPECT_NEAR(volume(evans_fung_rbc(4)), 94.1e-18, 0.005 * 94.1e-18);
  // Each subdivision halves the edge length: errors fall fourfold (order 2).
  for (int n = 3; n <= 5; ++n) {
    EXPECT_NEAR(order(area_error[n - 1], area_error[n]), 2.0, 0.2) << "area, subdivisions " << n;
    EXPECT_NEAR(order(volume_error[n - 1], volume_error[n]), 2.0, 0.2) << "volume, subdivisions " << n;
  }
  EXPECT_LT(area_error[5], 1e-3);
  EXPECT_LT(volume_error[5], 1e-3);
}

TEST(EvansFung, ThicknessAndDiameter) {
  const Mesh mesh = evans_fung_rbc(4);
  const auto z = mesh.vertices.row(2);
  // Nodes on the axis: the centre thickness is R0 C0 = 0.81 um exactly.
  double centre = 0;
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    if (mesh.vertices.col(v).head<2>().norm() == 0.0) centre += std::abs(z(v));
  }
  EXPECT_NEAR(centre, R0 * C0, 1e-15);
  EXPECT_NEAR(centre, 0.81e-6, 0.005e-6);
  // Largest thickness 2.57 um (at rho = 0.70), sampled by the nodes.
  EXPECT_NEAR(z.maxCoeff() - z.minCoeff(), 2.57e-6, 0.005e-6);
  // Rim nodes on z = 0 span the diameter 2 R0 = 7.82 um.
  EXPECT_NEAR(mesh.vertices.topRows<2>().colwise().norm().maxCoeff(), R0, 1e-15);
  // Every node on the Evans-Fung surface, written as rho^2 + (2 z / (R0 P(rho^2)))^2 = 1.
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const double rho2 = mesh.vertices.col(v).head<2>().squaredNorm() / (R0 * R0);
    const double P = C0 + C2 * rho2 + C4 * rho2 * rho2;
    ASSERT_NEAR(rho2 + std::pow(2 * z(v) / (R0 * P), 2), 1.0, 1e-14);
  }
}

TEST(EvansFung, ScalesWithR0) {
  const Mesh mesh = evans_fung_rbc(3, 2 * R0);
  EXPECT_NEAR(volume(mesh) / volume(evans_fung_rbc(3)), 8.0, 1e-12);
}

TEST(ZebrafishRbc, IsAnEllipsoidWithTheGivenAxes) {
  const double L = 10e-6, S = 6e-6, T = 2.5e-6;
  const double exact = 4.0 / 3.0 * pi * (L / 2) * (S / 2) * (T / 2);
  double error[6];
  for (int n = 3; n <= 5; ++n) {
    const Mesh mesh = zebrafish_rbc(n, L, S, T);
    ASSERT_NO_THROW(build_topology(mesh));
    error[n] = std::abs(volume(mesh) / exact - 1);
    // (2x/L)^2 + (2y/S)^2 + (2z/T)^2 = 1 at every node.
    const Eigen::Array3d half(L / 2, S / 2, T / 2);
    for (int v = 0; v < mesh.vertex_count(); ++v) {
      ASSERT_NEAR((mesh.vertices.col(v).array() / half).matrix().norm(), 1.0, 1e-14);
    }
    EXPECT_NEAR(mesh.vertices.row(2).maxCoeff(), T / 2, 1e-20);  // a node at the pole
  }
  EXPECT_NEAR(order(error[4], error[5]), 2.0, 0.2);
  EXPECT_LT(error[5], 2e-3);
}

TEST(ZebrafishRbc, DefaultsAreTheDocumentedAssumption) {
  const Mesh mesh = zebrafish_rbc(3);
  EXPECT_NEAR(mesh.vertices.row(2).maxCoeff(), assumed_zebrafish_rbc_thickness / 2, 1e-20);
  EXPECT_NEAR(mesh.vertices.row(0).maxCoeff(), assumed_zebrafish_rbc_long_axis / 2, 0.01 * assumed_zebrafish_rbc_long_axis);
  EXPECT_NEAR(mesh.vertices.row(1).maxCoeff(), assumed_zebrafish_rbc_short_axis / 2, 0.01 * assumed_zebrafish_rbc_short_axis);
}

TEST(ZebrafishRbc, RefusesAxesOutOfOrder) {
  EXPECT_THAT([] { zebrafish_rbc(2, 6e-6, 10e-6, 2.5e-6); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("not ordered long >= short >= thickness")));
  EXPECT_THROW(zebrafish_rbc(2, 10e-6, 6e-6, -1.0), Error);
}

TEST(Transform, RotatesScalesAndTranslates) {
  const Mesh original = evans_fung_rbc(2);
  Mesh mesh = original;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vec3(1, -2, 0.5).normalized()).toRotationMatrix();
  const Vec3 t(20e-6, -5e-6, 3e-6);
  transform(mesh, R, t, 1.5);
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    ASSERT_LT((mesh.vertices.col(v) - (R * (1.5 * original.vertices.col(v)) + t)).norm(), 1e-20);
  }
  EXPECT_NO_THROW(build_topology(mesh));  // still outward oriented
  EXPECT_NEAR(volume(mesh), std::pow(1.5, 3) * volume(original), 1e-12 * volume(mesh));
}

TEST(Transform, RefusesReflectionsShearsAndBadScales) {
  Mesh mesh = icosphere(1, 1.0);
  EXPECT_THAT([&] { transform(mesh, Eigen::Vector3d(1, 1, -1).asDiagonal(), Vec3::Zero()); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("not a proper rotation")));
  Eigen::Matrix3d shear = Eigen::Matrix3d::Identity();
  shear(0, 1) = 0.1;
  EXPECT_THROW(transform(mesh, shear, Vec3::Zero()), Error);
  EXPECT_THROW(transform(mesh, Eigen::Matrix3d::Identity(), Vec3::Zero(), 0.0), Error);
}

}  // namespace
}  // namespace plexus::membrane

// The shear law on single elements against analytic values: the single-triangle case and the
// uniaxial-tension table of validation-data.md §7.
#include <array>
#include <cmath>

#include <gtest/gtest.h>

#include "plexus/membrane/forces.hpp"

namespace plexus::membrane {
namespace {

Mesh triangle(const Vec3& x0, const Vec3& x1, const Vec3& x2) {
  Mesh mesh;
  mesh.vertices.resize(3, 3);
  mesh.vertices << x0, x1, x2;
  mesh.triangles = {{0, 1, 2}};
  return mesh;
}

Moduli skalak(double ks, double ka) {
  Moduli m;
  m.ks = ks;
  m.ka = ka;
  return m;
}

// validation-data.md §7: ks = 1, ka = 2 (dimensionless; the code is linear in both).
TEST(SkalakTriangle, InvariantsEnergyAndForces) {
  const Membrane membrane =
      make_sheet(triangle({0.9, 1.3, 0}, {0, 0, 0}, {1.5, 0.1, 0}), skalak(1, 2));
  Positions x(3, 3);
  x << Vec3(0.95, 1.45, 0.2), Vec3(0.05, -0.02, 0), Vec3(1.80, 0.05, -0.1);

  const TriangleReference& t = membrane.reference.triangles[0];
  const Vec3 e1 = x.col(1) - x.col(0), e2 = x.col(2) - x.col(0);
  const double a = e1.dot(e1), b = e1.dot(e2), c = e2.dot(e2);
  EXPECT_NEAR(t.g11 * a + 2 * t.g12 * b + t.g22 * c - 2, 0.7722135507, 1e-9);  // I1
  EXPECT_NEAR((a * c - b * b) * t.inv_det - 1, 0.8837759423, 1e-9);            // I2

  Positions forces = Positions::Zero(3, 3);
  EXPECT_NEAR(add_shear_forces(membrane, x, forces), 0.1499864333, 1e-9);
  const std::array<Vec3, 3> expected{Vec3(0.09734861, -0.81426561, -0.14901374),
                                     Vec3(0.64564982, 0.34344754, 0.01879550),
                                     Vec3(-0.74299843, 0.47081806, 0.13021825)};
  for (int i = 0; i < 3; ++i) {
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(forces(d, i), expected[i](d), 1e-8) << "node " << i << " axis " << d;
  }
}

// Principal tensions (N/m) of a right triangle with legs along x and y stretched by l1, l2:
// T1 = (dE/dl1) / (A0 l2), T2 = (dE/dl2) / (A0 l1), with dE/dl1 = -sum_i F_i,x X_i,x from the
// FEM forces (x_i = diag(l1, l2, 1) X_i).
struct Tensions {
  double t1, t2;
};

Tensions tensions(const Membrane& membrane, const Mesh& patch, double l1, double l2) {
  const Positions x = Eigen::Vector3d(l1, l2, 1).asDiagonal() * patch.vertices;
  Positions forces = Positions::Zero(3, 3);
  add_shear_forces(membrane, x, forces);
  double de_dl1 = 0, de_dl2 = 0;
  for (int i = 0; i < 3; ++i) {
    de_dl1 -= forces(0, i) * patch.vertices(0, i);
    de_dl2 -= forces(1, i) * patch.vertices(1, i);
  }
  const double a0 = membrane.reference.area;
  return {de_dl1 / (a0 * l2), de_dl2 / (a0 * l1)};
}

struct UniaxialCase {
  const char* law;
  ShearLaw shear_law;
  double c;  // ka / ks
  double l1, l2, t1;
};

// validation-data.md §7 (tension in units of Gs = ks/3, Barthès-Biesel normalisation).
constexpr std::array<UniaxialCase, 9> uniaxial_table{{
    {"neo-Hookean", ShearLaw::neo_hookean, 0, 1.10, 0.9535, 0.28691},
    {"neo-Hookean", ShearLaw::neo_hookean, 0, 1.50, 0.8165, 1.29279},
    {"neo-Hookean", ShearLaw::neo_hookean, 0, 2.00, 0.7071, 2.47487},
    {"Skalak C=1", ShearLaw::skalak, 1, 1.10, 0.9470, 0.33270},
    {"Skalak C=1", ShearLaw::skalak, 1, 1.50, 0.7322, 2.78730},
    {"Skalak C=1", ShearLaw::skalak, 1, 2.00, 0.5423, 11.25486},
    {"Skalak C=10", ShearLaw::skalak, 10, 1.10, 0.9152, 0.38757},
    {"Skalak C=10", ShearLaw::skalak, 10, 1.50, 0.6747, 3.02410},
    {"Skalak C=10", ShearLaw::skalak, 10, 2.00, 0.5046, 12.07780},
}};

TEST(ShearLaw, UniaxialTensionTable) {
  const double gs = 5.3e-6, size = 0.3e-6;  // SI: any Gs and size give the same ratios
  const Mesh patch = triangle({0, 0, 0}, {size, 0, 0}, {0, size, 0});
  for (const UniaxialCase& u : uniaxial_table) {
    Moduli m;
    m.shear_law = u.shear_law;
    m.ks = 3 * gs;
    m.ka = u.c * m.ks;
    const Membrane membrane = make_sheet(patch, m);
    // T2(l2) = 0 by bisection: T2 < 0 for a strongly compressed l2, > 0 at l2 = 1.
    double lo = 0.2, hi = 1.0;
    ASSERT_LT(tensions(membrane, patch, u.l1, lo).t2, 0);
    ASSERT_GT(tensions(membrane, patch, u.l1, hi).t2, 0);
    for (int k = 0; k < 60; ++k) {
      const double mid = 0.5 * (lo + hi);
      (tensions(membrane, patch, u.l1, mid).t2 < 0 ? lo : hi) = mid;
    }
    const double l2 = 0.5 * (lo + hi);
    EXPECT_NEAR(l2, u.l2, 1e-3 * u.l2) << u.law << " l1 = " << u.l1;
    EXPECT_NEAR(tensions(membrane, patch, u.l1, l2).t1 / gs, u.t1, 1e-3 * u.t1) << u.law << " l1 = " << u.l1;
  }
}

// Small strain: an equibiaxial stretch 1 + e gives the isotropic tension 2 K e (K area modulus),
// and a pure shear (1 + e, 1 - e) the tension difference T1 - T2 = 4 Gs e.
TEST(ShearLaw, SmallStrainModuli) {
  const double size = 0.3e-6, e = 1e-6;
  const Mesh patch = triangle({0, 0, 0}, {size, 0, 0}, {0, size, 0});
  for (ShearLaw law : {ShearLaw::skalak, ShearLaw::neo_hookean}) {
    Moduli m;
    m.shear_law = law;
    m.ks = 15e-6;
    m.ka = law == ShearLaw::skalak ? 200e-6 : 0;
    const Membrane membrane = make_sheet(patch, m);
    const Tensions dilation = tensions(membrane, patch, 1 + e, 1 + e);
    EXPECT_NEAR(dilation.t1 / (2 * area_modulus(m) * e), 1, 1e-5);
    const Tensions shear = tensions(membrane, patch, 1 + e, 1 - e);
    EXPECT_NEAR((shear.t1 - shear.t2) / (4 * shear_modulus(m) * e), 1, 1e-5);
  }
}

}  // namespace
}  // namespace plexus::membrane

// Shear energy by linear-triangle FEM (seed eqs. 8-10; Charrier et al. 1989, Krüger 2012).
//
// Per triangle, with e1 = x1 - x0, e2 = x2 - x0 and a = e1.e1, b = e1.e2, c = e2.e2:
//   I1 = g11 a + 2 g12 b + g22 c - 2,   I2 = (a c - b^2) / det M0 - 1,
//   E  = A0 W(I1, I2),
//   dE/de1 = 2 E_a e1 + E_b e2,  dE/de2 = E_b e1 + 2 E_c e2  (E_a = dE/da, ...),
// and the forces are F1 = -dE/de1, F2 = -dE/de2, F0 = -(F1 + F2). They are combinations of the
// edge vectors, so their sum and their torque vanish exactly.
#include <cassert>

#include <Eigen/Geometry>

#include "plexus/membrane/forces.hpp"

namespace plexus::membrane {

namespace {

struct StrainInvariants {
  double i1, i2;
};

// dW/dI1 and dW/dI2 of the shear law.
struct LawDerivatives {
  double w1, w2;
};

inline double law_energy(const Moduli& m, StrainInvariants s) {
  if (m.shear_law == ShearLaw::skalak) {
    return m.ks / 12 * (s.i1 * s.i1 + 2 * s.i1 - 2 * s.i2) + m.ka / 12 * s.i2 * s.i2;
  }
  return m.ks / 6 * (s.i1 + 1 / (s.i2 + 1) - 1);
}

inline LawDerivatives law_derivatives(const Moduli& m, StrainInvariants s) {
  if (m.shear_law == ShearLaw::skalak) {
    return {m.ks / 6 * (s.i1 + 1), -m.ks / 6 + m.ka / 6 * s.i2};
  }
  const double j2 = s.i2 + 1;  // (l1 l2)^2, the squared area ratio
  return {m.ks / 6, -m.ks / 6 / (j2 * j2)};
}

}  // namespace

double shear_energy(const Membrane& membrane, const Positions& x) {
  assert(x.cols() == membrane.reference.vertex_count);
  double energy = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const Vec3 e1 = x.col(t.v[1]) - x.col(t.v[0]);
    const Vec3 e2 = x.col(t.v[2]) - x.col(t.v[0]);
    const double a = e1.dot(e1), b = e1.dot(e2), c = e2.dot(e2);
    const StrainInvariants s{t.g11 * a + 2 * t.g12 * b + t.g22 * c - 2, (a * c - b * b) * t.inv_det - 1};
    energy += t.area * law_energy(membrane.moduli, s);
  }
  return energy;
}

double add_shear_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(x.cols() == membrane.reference.vertex_count && forces.cols() == x.cols());
  const Moduli& moduli = membrane.moduli;
  double energy = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const Vec3 e1 = x.col(t.v[1]) - x.col(t.v[0]);
    const Vec3 e2 = x.col(t.v[2]) - x.col(t.v[0]);
    const double a = e1.dot(e1), b = e1.dot(e2), c = e2.dot(e2);
    const StrainInvariants s{t.g11 * a + 2 * t.g12 * b + t.g22 * c - 2, (a * c - b * b) * t.inv_det - 1};
    energy += t.area * law_energy(moduli, s);

    const LawDerivatives d = law_derivatives(moduli, s);
    const double dE_da = t.area * (d.w1 * t.g11 + d.w2 * c * t.inv_det);
    const double dE_db = t.area * (2 * d.w1 * t.g12 - 2 * d.w2 * b * t.inv_det);
    const double dE_dc = t.area * (d.w1 * t.g22 + d.w2 * a * t.inv_det);
    const Vec3 dE_de1 = 2 * dE_da * e1 + dE_db * e2;
    const Vec3 dE_de2 = dE_db * e1 + 2 * dE_dc * e2;
    forces.col(t.v[0]) += dE_de1 + dE_de2;
    forces.col(t.v[1]) -= dE_de1;
    forces.col(t.v[2]) -= dE_de2;
  }
  return energy;
}

}  // namespace plexus::membrane

// Private to the membrane library: the per-element kernels behind forces.hpp. One pass over the
// triangles computes any combination of the shear, area and volume terms (each term's force is a
// combination of the same two edge vectors, so the terms share the loads, the Gram matrix and the
// scatter), one pass over the hinges computes the bending term. Positions and forces are the
// contiguous x,y,z columns of Positions; the loops allocate nothing and call nothing out of line.
#pragma once
#include <cmath>

#include <Eigen/Geometry>

#include "plexus/membrane/forces.hpp"

namespace plexus::membrane::detail {

inline Vec3 node(const double* __restrict x, int i) { return Eigen::Map<const Vec3>(x + 3 * i); }
inline void add_to_node(double* __restrict f, int i, const Vec3& v) { Eigen::Map<Vec3>(f + 3 * i) += v; }

// Gram matrix [[a, b], [b, c]] of the edges e1 = x1 - x0, e2 = x2 - x0 of a triangle. By
// Lagrange's identity det = a c - b^2 = |e1 x e2|^2 = (2 A_t)^2.
struct Gram {
  double a, b, c;
  double det() const { return a * c - b * b; }
};
inline Gram gram(const Vec3& e1, const Vec3& e2) { return {e1.dot(e1), e1.dot(e2), e2.dot(e2)}; }

// Strain invariants of the linear triangle (forces.hpp): I1 = tr(M0^-1 M) - 2, I2 = det M / det M0 - 1.
struct StrainInvariants {
  double i1, i2;
};
inline StrainInvariants strain_invariants(const TriangleReference& t, const Gram& m) {
  return {t.g11 * m.a + 2 * t.g12 * m.b + t.g22 * m.c - 2, m.det() * t.inv_det - 1};
}

// Shear law W(I1, I2) per reference area and dW/dI1, dW/dI2 (moduli.hpp).
inline double law_energy(const Moduli& m, StrainInvariants s) {
  if (m.shear_law == ShearLaw::skalak) {
    return m.ks / 12 * (s.i1 * s.i1 + 2 * s.i1 - 2 * s.i2) + m.ka / 12 * s.i2 * s.i2;
  }
  return m.ks / 6 * (s.i1 + 1 / (s.i2 + 1) - 1);
}
struct LawDerivatives {
  double w1, w2;
};
inline LawDerivatives law_derivatives(const Moduli& m, StrainInvariants s) {
  if (m.shear_law == ShearLaw::skalak) return {m.ks / 6 * (s.i1 + 1), -m.ks / 6 + m.ka / 6 * s.i2};
  const double j2 = s.i2 + 1;  // (l1 l2)^2, the squared area ratio
  return {m.ks / 6, -m.ks / 6 / (j2 * j2)};
}

// The coefficients of the triangle pass that are constant over the mesh.
struct TriangleCoefficients {
  double local_area = 0;   // kAl
  double global_area = 0;  // dE_At/dA = kAt (A - A0)/A0, from the totals of a first pass
  double volume = 0;       // dE_V/dV / 6 = kV A0 (V - V0)/V0^2 / 6, from the totals of a first pass
  Vec3 origin = Vec3::Zero();  // node 0: the volume is summed relative to it (exact far from the origin)
};
struct TriangleEnergies {
  double shear = 0;
  double local_area_sum = 0;  // sum_t (A_t - A0_t)^2 / A0_t
};

// Forces of the selected triangle terms, added into f. Per triangle, with e1 = x1 - x0,
// e2 = x2 - x0 and the Gram entries a, b, c, every term's energy is a function of (a, b, c) except
// the volume's, so
//   dE/de1 = 2 E_a e1 + E_b e2,  dE/de2 = E_b e1 + 2 E_c e2,   (E_a = dE/da, ...)
// shear (skalak.cpp):  E_a = A0 (W1 g11 + W2 c / det M0), E_b = 2 A0 (W1 g12 - W2 b / det M0),
//                      E_c = A0 (W1 g22 + W2 a / det M0);
// area (dupin.cpp):    A_t = sqrt(det)/2, dA_t/d(a, b, c) = (c, -2 b, a) / (4 sqrt(det)), times
//                      dE/dA_t = kAl (A_t - A0_t)/A0_t + kAt (A - A0)/A0.
// Volume, with p0 = x0 - r (r the origin node) and n = e1 x e2: the triangle's tetrahedron
// p0.(p1 x p2)/6 has the gradients (e2 x p0)/6 at x1, (p0 x e1)/6 at x2 and (n - e2 x p0 - p0 x e1)/6
// at x0. The forces are F1 = -dE/dx1, F2 = -dE/dx2 and F0 = -(F1 + F2) - dE_V/dV n/6.
template <bool Shear, bool Area, bool Volume>
void add_triangle_forces(const Membrane& membrane, const double* __restrict x, double* __restrict f,
                         const TriangleCoefficients& k, TriangleEnergies& energy) {
  const Moduli& moduli = membrane.moduli;
  double shear = 0, local_area_sum = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const Vec3 x0 = node(x, t.v[0]);
    const Vec3 e1 = node(x, t.v[1]) - x0, e2 = node(x, t.v[2]) - x0;
    const Gram m = gram(e1, e2);
    double dE_da = 0, dE_db = 0, dE_dc = 0;
    if constexpr (Shear) {
      const StrainInvariants s = strain_invariants(t, m);
      shear += t.area * law_energy(moduli, s);
      const LawDerivatives d = law_derivatives(moduli, s);
      const double w2 = d.w2 * t.inv_det;
      dE_da = t.area * (d.w1 * t.g11 + w2 * m.c);
      dE_db = 2 * t.area * (d.w1 * t.g12 - w2 * m.b);
      dE_dc = t.area * (d.w1 * t.g22 + w2 * m.a);
    }
    if constexpr (Area) {
      const double twice_area = std::sqrt(m.det());
      const double da = 0.5 * twice_area - t.area;
      local_area_sum += da * da / t.area;
      const double s = (k.local_area * da / t.area + k.global_area) / (4 * twice_area);
      dE_da += s * m.c;
      dE_db -= 2 * s * m.b;
      dE_dc += s * m.a;
    }
    Vec3 f1 = -(2 * dE_da) * e1 - dE_db * e2;
    Vec3 f2 = -dE_db * e1 - (2 * dE_dc) * e2;
    Vec3 f0 = -(f1 + f2);
    if constexpr (Volume) {
      const Vec3 p0 = x0 - k.origin;
      const Vec3 g1 = e2.cross(p0), g2 = p0.cross(e1);
      f1 -= k.volume * g1;
      f2 -= k.volume * g2;
      f0 -= k.volume * (e1.cross(e2) - g1 - g2);
    }
    add_to_node(f, t.v[0], f0);
    add_to_node(f, t.v[1], f1);
    add_to_node(f, t.v[2], f2);
  }
  energy.shear += shear;
  energy.local_area_sum += local_area_sum;
}

// Total area A = sum_t sqrt(det M_t)/2 and enclosed volume V = sum_t p0.(e1 x e2)/6 (p0 = x0 - r).
struct SurfaceTotals {
  double area = 0, volume = 0;
};
inline SurfaceTotals surface_totals(const Membrane& membrane, const double* __restrict x) {
  const Vec3 r = node(x, 0);
  double twice_area = 0, six_volume = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const Vec3 x0 = node(x, t.v[0]);
    const Vec3 n = (node(x, t.v[1]) - x0).cross(node(x, t.v[2]) - x0);
    twice_area += std::sqrt(n.squaredNorm());
    six_volume += (x0 - r).dot(n);
  }
  return {0.5 * twice_area, six_volume / 6};
}

}  // namespace plexus::membrane::detail

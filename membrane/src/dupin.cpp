// Volume, area and bending penalties after Dupin et al., Phys. Rev. E 75, 066707 (2007), with the
// SI normalisations written in forces.hpp. The volume and area forces come from the shared
// triangle kernel detail::add_triangle_forces (element_forces.hpp); the global coefficients
//   dE_V/dV = kV A0 (V - V0)/V0^2,   dE_At/dA = kAt (A - A0)/A0
// need the totals V and A first (detail::surface_totals), so that the forces stay the exact gradient.
#include <cassert>
#include <cmath>

#include "element_forces.hpp"

namespace plexus::membrane {

namespace {

// Dihedral angle of hinge h as (cos theta, sin theta), Blondel & Karplus 1996 with
// i = opposite0, j = v0, k = v1, l = opposite1: F = xi - xj, G = xj - xk, H = xl - xk,
// A = F x G, B = H x G, cos = A.B/(|A||B|), sin = (B x A).G/(|A||B||G|). Since B is normal to G,
// (B x A).G = B.(A x G) = B.(G (F.G) - F |G|^2) = -|G|^2 F.B, so sin = -|G| F.B/(|A||B|).
struct Dihedral {
  Vec3 f, g, h, a, b;
  double aa, bb, inv_aabb;  // |A|^2, |B|^2, 1/(|A|^2 |B|^2)
  double g_norm, inv_g;     // |G|, 1/|G|
  double cos_theta, sin_theta;
};

inline Dihedral dihedral(const HingeReference& e, const double* __restrict x) {
  Dihedral d;
  const Vec3 xj = detail::node(x, e.v0), xk = detail::node(x, e.v1);
  d.f = detail::node(x, e.opposite0) - xj;
  d.g = xj - xk;
  d.h = detail::node(x, e.opposite1) - xk;
  d.a = d.f.cross(d.g);
  d.b = d.h.cross(d.g);
  d.aa = d.a.squaredNorm();
  d.bb = d.b.squaredNorm();
  d.inv_aabb = 1 / (d.aa * d.bb);
  const double gg = d.g.squaredNorm();
  d.inv_g = 1 / std::sqrt(gg);
  d.g_norm = gg * d.inv_g;
  const double inv_ab = std::sqrt(d.inv_aabb);
  d.cos_theta = d.a.dot(d.b) * inv_ab;
  d.sin_theta = -d.g_norm * d.f.dot(d.b) * inv_ab;
  return d;
}

// cos(theta - theta0) and sin(theta - theta0) without trigonometric calls.
inline double cos_deviation(const Dihedral& d, const HingeReference& e) {
  return d.cos_theta * e.cos_angle + d.sin_theta * e.sin_angle;
}
inline double sin_deviation(const Dihedral& d, const HingeReference& e) {
  return d.sin_theta * e.cos_angle - d.cos_theta * e.sin_angle;
}

double volume_strain(const Membrane& membrane, double volume) {
  return (volume - membrane.reference.volume) / membrane.reference.volume;
}

}  // namespace

DihedralAngle dihedral_angle(const HingeReference& hinge, const Positions& x) {
  const Dihedral d = dihedral(hinge, x.data());
  return {d.cos_theta, d.sin_theta};
}

double enclosed_volume(const Membrane& membrane, const Positions& x) {
  return detail::surface_totals(membrane, x.data()).volume;
}

double surface_area(const Membrane& membrane, const Positions& x) {
  return detail::surface_totals(membrane, x.data()).area;
}

double volume_energy(const Membrane& membrane, const Positions& x) {
  const double strain = volume_strain(membrane, enclosed_volume(membrane, x));
  return 0.5 * membrane.moduli.volume * membrane.reference.area * strain * strain;
}

double add_volume_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  const ReferenceState& ref = membrane.reference;
  const double strain = volume_strain(membrane, enclosed_volume(membrane, x));
  detail::TriangleCoefficients k;
  k.volume = membrane.moduli.volume * ref.area * strain / ref.volume / 6;
  k.origin = x.col(0);
  detail::TriangleEnergies unused;
  detail::add_triangle_forces<false, false, true>(membrane, x.data(), forces.data(), k, unused);
  return 0.5 * membrane.moduli.volume * ref.area * strain * strain;
}

double local_area_energy(const Membrane& membrane, const Positions& x) {
  double sum = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const Vec3 x0 = x.col(t.v[0]);
    const double da = 0.5 * std::sqrt(detail::gram(x.col(t.v[1]) - x0, x.col(t.v[2]) - x0).det()) - t.area;
    sum += da * da / t.area;
  }
  return 0.5 * membrane.moduli.local_area * sum;
}

double global_area_energy(const Membrane& membrane, const Positions& x) {
  const double a0 = membrane.reference.area;
  const double da = surface_area(membrane, x) - a0;
  return 0.5 * membrane.moduli.global_area * da * da / a0;
}

double add_local_area_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  detail::TriangleCoefficients k;
  k.local_area = membrane.moduli.local_area;
  detail::TriangleEnergies energy;
  detail::add_triangle_forces<false, true, false>(membrane, x.data(), forces.data(), k, energy);
  return 0.5 * k.local_area * energy.local_area_sum;
}

double add_global_area_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  const double a0 = membrane.reference.area, kt = membrane.moduli.global_area;
  const double da = surface_area(membrane, x) - a0;
  detail::TriangleCoefficients k;
  k.global_area = kt * da / a0;
  detail::TriangleEnergies unused;
  detail::add_triangle_forces<false, true, false>(membrane, x.data(), forces.data(), k, unused);
  return 0.5 * kt * da * da / a0;
}

void add_area_forces(const Membrane& membrane, const Positions& x, Positions& forces, MembraneEnergy& energy) {
  assert(forces.cols() == x.cols());
  const double a0 = membrane.reference.area, kt = membrane.moduli.global_area;
  const double da = kt > 0 ? surface_area(membrane, x) - a0 : 0;
  detail::TriangleCoefficients k;
  k.local_area = membrane.moduli.local_area;
  k.global_area = kt * da / a0;
  detail::TriangleEnergies e;
  detail::add_triangle_forces<false, true, false>(membrane, x.data(), forces.data(), k, e);
  energy.local_area = 0.5 * k.local_area * e.local_area_sum;
  energy.global_area = 0.5 * kt * da * da / a0;
}

double bending_energy(const Membrane& membrane, const Positions& x) {
  double energy = 0;
  for (const HingeReference& e : membrane.reference.hinges) energy += 1 - cos_deviation(dihedral(e, x.data()), e);
  return membrane.moduli.bending * energy;
}

// dE/dtheta = kb sin(theta - theta0), with the angle's gradient (Blondel & Karplus 1996, eq. 27):
//   dtheta/dxi = -|G|/|A|^2 A,   dtheta/dxl = |G|/|B|^2 B,
//   dtheta/dxj = (|G|/|A|^2 + F.G/(|A|^2 |G|)) A - H.G/(|B|^2 |G|) B,
//   dtheta/dxk = (H.G/(|B|^2 |G|) - |G|/|B|^2) B - F.G/(|A|^2 |G|) A.
// One pass over the hinges; per hinge two square roots, two divisions and no trigonometric call.
double add_bending_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  const double kb = membrane.moduli.bending;
  const double* __restrict xp = x.data();
  double* __restrict fp = forces.data();
  double energy = 0;
  for (const HingeReference& e : membrane.reference.hinges) {
    const Dihedral d = dihedral(e, xp);
    energy += 1 - cos_deviation(d, e);
    const double dE_dtheta = kb * sin_deviation(d, e);
    const Vec3 a_term = (dE_dtheta * d.bb * d.inv_aabb) * d.a;  // dE/dtheta A/|A|^2
    const Vec3 b_term = (dE_dtheta * d.aa * d.inv_aabb) * d.b;  // dE/dtheta B/|B|^2
    const double g_norm = d.g_norm, fg = d.f.dot(d.g) * d.inv_g, hg = d.h.dot(d.g) * d.inv_g;
    detail::add_to_node(fp, e.opposite0, g_norm * a_term);
    detail::add_to_node(fp, e.opposite1, -g_norm * b_term);
    detail::add_to_node(fp, e.v0, hg * b_term - (g_norm + fg) * a_term);
    detail::add_to_node(fp, e.v1, fg * a_term + (g_norm - hg) * b_term);
  }
  return kb * energy;
}

}  // namespace plexus::membrane

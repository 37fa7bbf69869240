// Volume, area and bending penalties after Dupin et al., Phys. Rev. E 75, 066707 (2007), with the
// SI normalisations written in forces.hpp. The volume and area forces come from the shared
// triangle kernel detail::triangle_terms (element_forces.hpp); the global coefficients
//   dE_V/dV = kV A0 (V - V0)/V0^2,   dE_At/dA = kAt (A - A0)/A0
// need the totals V and A first (detail::surface_totals), so that the forces stay the exact gradient.
#include <cassert>
#include <cmath>

#include "element_forces.hpp"

namespace plexus::membrane {

namespace {

using detail::block;
using detail::Lanes;
using detail::Vec3Lanes;

double volume_strain(const Membrane& membrane, double volume) {
  return (volume - membrane.reference.volume) / membrane.reference.volume;
}

// Dihedral angle of a block of hinges, Blondel & Karplus 1996 with i = opposite0, j = v0,
// k = v1, l = opposite1: F = xi - xj, G = xj - xk, H = xl - xk, A = F x G, B = H x G,
//   cos theta = A.B/(|A||B|),  sin theta = (B x A).G/(|A||B||G|) = -|G| F.B/(|A||B|)
// (B is normal to G, so (B x A).G = B.(A x G) = B.(G (F.G) - F |G|^2) = -|G|^2 F.B).
struct Dihedrals {
  Vec3Lanes f, g, h, a, b;
  Lanes aa, bb, inv_aabb;  // |A|^2, |B|^2, 1/(|A|^2 |B|^2)
  Lanes g_norm, inv_g;     // |G|, 1/|G|
  Lanes cos_theta, sin_theta;
  Lanes cos0, sin0;  // of the reference angle
};

Dihedrals dihedrals(const std::vector<HingeReference>& hinges, int start, int used, const double* __restrict x) {
  Dihedrals d;
  Vec3Lanes xi, xj, xk, xl;
  for (int l = 0; l < block; ++l) {
    const HingeReference& e = hinges[start + std::min(l, used - 1)];
    detail::load_node(xi, l, x, e.opposite0);
    detail::load_node(xj, l, x, e.v0);
    detail::load_node(xk, l, x, e.v1);
    detail::load_node(xl, l, x, e.opposite1);
    d.cos0[l] = e.cos_angle;
    d.sin0[l] = e.sin_angle;
  }
  d.f = xi - xj;
  d.g = xj - xk;
  d.h = xl - xk;
  d.a = cross(d.f, d.g);
  d.b = cross(d.h, d.g);
  d.aa = dot(d.a, d.a);
  d.bb = dot(d.b, d.b);
  d.inv_aabb = (d.aa * d.bb).inverse();
  const Lanes gg = dot(d.g, d.g);
  d.inv_g = gg.sqrt().inverse();
  d.g_norm = gg * d.inv_g;
  const Lanes inv_ab = d.inv_aabb.sqrt();
  d.cos_theta = dot(d.a, d.b) * inv_ab;
  d.sin_theta = -d.g_norm * dot(d.f, d.b) * inv_ab;
  return d;
}

// E_B = kb sum (1 - cos(theta - theta0)) and, if Forces, the forces added into f:
// dE/dtheta = kb sin(theta - theta0), with the angle's gradient (Blondel & Karplus 1996, eq. 27):
//   dtheta/dxi = -|G|/|A|^2 A,   dtheta/dxl = |G|/|B|^2 B,
//   dtheta/dxj = (|G|/|A|^2 + F.G/(|A|^2 |G|)) A - H.G/(|B|^2 |G|) B,
//   dtheta/dxk = (H.G/(|B|^2 |G|) - |G|/|B|^2) B - F.G/(|A|^2 |G|) A.
// cos and sin of theta - theta0 come from those of theta and theta0: no trigonometric call.
template <bool Forces>
double bending_terms(const Membrane& membrane, const double* __restrict x, double* __restrict f) {
  const double kb = membrane.moduli.bending;
  const std::vector<HingeReference>& hinges = membrane.reference.hinges;
  const int n = static_cast<int>(hinges.size());
  Lanes energy = Lanes::Zero();
  for (int s = 0; s < n; s += block) {
    const int used = std::min(block, n - s);
    const Dihedrals d = dihedrals(hinges, s, used, x);
    energy += detail::used_lanes(used) * (1.0 - (d.cos_theta * d.cos0 + d.sin_theta * d.sin0));
    if constexpr (Forces) {
      const Lanes dE_dtheta = kb * (d.sin_theta * d.cos0 - d.cos_theta * d.sin0);
      const Lanes ca = dE_dtheta * d.bb * d.inv_aabb;  // dE/dtheta / |A|^2
      const Lanes cb = dE_dtheta * d.aa * d.inv_aabb;  // dE/dtheta / |B|^2
      const Lanes fg = dot(d.f, d.g) * d.inv_g, hg = dot(d.h, d.g) * d.inv_g;
      const Vec3Lanes fi = (d.g_norm * ca) * d.a;
      const Vec3Lanes fl = (-d.g_norm * cb) * d.b;
      const Vec3Lanes fj = (hg * cb) * d.b - ((d.g_norm + fg) * ca) * d.a;
      const Vec3Lanes fk = (fg * ca) * d.a + ((d.g_norm - hg) * cb) * d.b;
      for (int l = 0; l < used; ++l) {
        const HingeReference& e = hinges[s + l];
        detail::add_to_node(f, e.opposite0, fi, l);
        detail::add_to_node(f, e.v0, fj, l);
        detail::add_to_node(f, e.v1, fk, l);
        detail::add_to_node(f, e.opposite1, fl, l);
      }
    }
  }
  return kb * detail::lane_sum(energy);
}

}  // namespace

DihedralAngle dihedral_angle(const HingeReference& hinge, const Positions& x) {
  const Dihedrals d = dihedrals({hinge}, 0, 1, x.data());
  return {d.cos_theta[0], d.sin_theta[0]};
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
  detail::triangle_terms<false, false, true, true>(membrane, x.data(), forces.data(), k);
  return 0.5 * membrane.moduli.volume * ref.area * strain * strain;
}

double local_area_energy(const Membrane& membrane, const Positions& x) {
  const detail::TriangleEnergies e = detail::triangle_terms<false, true, false, false>(membrane, x.data(), nullptr, {});
  return 0.5 * membrane.moduli.local_area * e.local_area_sum;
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
  const detail::TriangleEnergies e = detail::triangle_terms<false, true, false, true>(membrane, x.data(), forces.data(), k);
  return 0.5 * k.local_area * e.local_area_sum;
}

double add_global_area_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  const double a0 = membrane.reference.area, kt = membrane.moduli.global_area;
  const double da = surface_area(membrane, x) - a0;
  detail::TriangleCoefficients k;
  k.global_area = kt * da / a0;
  detail::triangle_terms<false, true, false, true>(membrane, x.data(), forces.data(), k);
  return 0.5 * kt * da * da / a0;
}

void add_area_forces(const Membrane& membrane, const Positions& x, Positions& forces, MembraneEnergy& energy) {
  assert(forces.cols() == x.cols());
  const double a0 = membrane.reference.area, kt = membrane.moduli.global_area;
  const double da = kt > 0 ? surface_area(membrane, x) - a0 : 0;
  detail::TriangleCoefficients k;
  k.local_area = membrane.moduli.local_area;
  k.global_area = kt * da / a0;
  const detail::TriangleEnergies e = detail::triangle_terms<false, true, false, true>(membrane, x.data(), forces.data(), k);
  energy.local_area = 0.5 * k.local_area * e.local_area_sum;
  energy.global_area = 0.5 * kt * da * da / a0;
}

double bending_energy(const Membrane& membrane, const Positions& x) {
  return bending_terms<false>(membrane, x.data(), nullptr);
}

double add_bending_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  return bending_terms<true>(membrane, x.data(), forces.data());
}

}  // namespace plexus::membrane

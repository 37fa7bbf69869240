// Volume, area and bending penalties after Dupin et al., Phys. Rev. E 75, 066707 (2007), with the
// SI normalisations written in forces.hpp.
#include <cassert>

#include <Eigen/Geometry>
#include <cmath>

#include "plexus/membrane/forces.hpp"

namespace plexus::membrane {

namespace {

// Signed volume of the tetrahedron (r, x0, x1, x2) for the triangle's nodes taken relative to a
// point r of the mesh (node 0), which keeps the sum exact for cells far from the origin.
inline double tetra_volume(const Vec3& p0, const Vec3& p1, const Vec3& p2) { return p0.dot(p1.cross(p2)) / 6; }

inline double triangle_area(const TriangleReference& t, const Positions& x) {
  const Vec3 x0 = x.col(t.v[0]);
  return 0.5 * (x.col(t.v[1]) - x0).cross(x.col(t.v[2]) - x0).norm();
}

// Dihedral angle of hinge h as (cos theta, sin theta), Blondel & Karplus 1996 with
// i = opposite0, j = v0, k = v1, l = opposite1: F = xi - xj, G = xj - xk, H = xl - xk,
// A = F x G, B = H x G, cos = A.B/(|A||B|), sin = (B x A).G/(|A||B||G|).
struct Dihedral {
  Vec3 f, g, h, a, b;
  double cos_theta, sin_theta;
};

inline Dihedral dihedral(const HingeReference& e, const Positions& x) {
  Dihedral d;
  d.f = x.col(e.opposite0) - x.col(e.v0);
  d.g = x.col(e.v0) - x.col(e.v1);
  d.h = x.col(e.opposite1) - x.col(e.v1);
  d.a = d.f.cross(d.g);
  d.b = d.h.cross(d.g);
  const double ab = std::sqrt(d.a.squaredNorm() * d.b.squaredNorm());
  d.cos_theta = d.a.dot(d.b) / ab;
  d.sin_theta = d.b.cross(d.a).dot(d.g) / (ab * d.g.norm());
  return d;
}

// sin(theta - theta0) and cos(theta - theta0) without trigonometric calls.
inline double sin_deviation(const Dihedral& d, const HingeReference& e) {
  return d.sin_theta * e.cos_angle - d.cos_theta * e.sin_angle;
}
inline double cos_deviation(const Dihedral& d, const HingeReference& e) {
  return d.cos_theta * e.cos_angle + d.sin_theta * e.sin_angle;
}

}  // namespace

DihedralAngle dihedral_angle(const HingeReference& hinge, const Positions& x) {
  const Dihedral d = dihedral(hinge, x);
  return {d.cos_theta, d.sin_theta};
}

double enclosed_volume(const Membrane& membrane, const Positions& x) {
  const Vec3 r = x.col(0);
  double v = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    v += tetra_volume(x.col(t.v[0]) - r, x.col(t.v[1]) - r, x.col(t.v[2]) - r);
  }
  return v;
}

double surface_area(const Membrane& membrane, const Positions& x) {
  double a = 0;
  for (const TriangleReference& t : membrane.reference.triangles) a += triangle_area(t, x);
  return a;
}

double volume_energy(const Membrane& membrane, const Positions& x) {
  const ReferenceState& ref = membrane.reference;
  const double strain = (enclosed_volume(membrane, x) - ref.volume) / ref.volume;
  return 0.5 * membrane.moduli.volume * ref.area * strain * strain;
}

// dE_V/dV = kV A0 (V - V0)/V0^2; dV/dx0 = (x1 x x2)/6 and cyclic (relative to node 0).
double add_volume_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(forces.cols() == x.cols());
  const ReferenceState& ref = membrane.reference;
  const double v = enclosed_volume(membrane, x);
  const double strain = (v - ref.volume) / ref.volume;
  const double c = -membrane.moduli.volume * ref.area * strain / ref.volume / 6;
  const Vec3 r = x.col(0);
  for (const TriangleReference& t : ref.triangles) {
    const Vec3 p0 = x.col(t.v[0]) - r, p1 = x.col(t.v[1]) - r, p2 = x.col(t.v[2]) - r;
    forces.col(t.v[0]) += c * p1.cross(p2);
    forces.col(t.v[1]) += c * p2.cross(p0);
    forces.col(t.v[2]) += c * p0.cross(p1);
  }
  return 0.5 * membrane.moduli.volume * ref.area * strain * strain;
}

double local_area_energy(const Membrane& membrane, const Positions& x) {
  double energy = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const double da = triangle_area(t, x) - t.area;
    energy += da * da / t.area;
  }
  return 0.5 * membrane.moduli.local_area * energy;
}

// Both area penalties in one pass over the triangles, dE/dA_t = kAl (A_t - A0_t)/A0_t + kAt (A - A0)/A0
// (the total A from a first pass), with dA_t/dx0 = 1/2 n x (x2 - x1) and cyclic, n the unit normal.
namespace {
struct AreaEnergies {
  double local, global;
};
AreaEnergies add_area_penalties(const Membrane& membrane, const Positions& x, Positions& forces, bool local,
                                bool global) {
  const double kl = local ? membrane.moduli.local_area : 0;
  const double a0 = membrane.reference.area;
  const double da_total = global ? surface_area(membrane, x) - a0 : 0;
  const double c_global = global ? -membrane.moduli.global_area * da_total / a0 : 0;
  double local_sum = 0;
  for (const TriangleReference& t : membrane.reference.triangles) {
    const Vec3 x0 = x.col(t.v[0]), x1 = x.col(t.v[1]), x2 = x.col(t.v[2]);
    const Vec3 normal = (x1 - x0).cross(x2 - x0);
    const double twice_area = normal.norm();
    const double da = 0.5 * twice_area - t.area;
    local_sum += da * da / t.area;
    const Vec3 half_n = (0.5 * (c_global - kl * da / t.area) / twice_area) * normal;
    forces.col(t.v[0]) += half_n.cross(x2 - x1);
    forces.col(t.v[1]) += half_n.cross(x0 - x2);
    forces.col(t.v[2]) += half_n.cross(x1 - x0);
  }
  return {0.5 * kl * local_sum, global ? 0.5 * membrane.moduli.global_area * da_total * da_total / a0 : 0};
}
}  // namespace

double add_local_area_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  return add_area_penalties(membrane, x, forces, true, false).local;
}

double add_global_area_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  return add_area_penalties(membrane, x, forces, false, true).global;
}

void add_area_forces(const Membrane& membrane, const Positions& x, Positions& forces, MembraneEnergy& energy) {
  const AreaEnergies e = add_area_penalties(membrane, x, forces, membrane.moduli.local_area > 0,
                                            membrane.moduli.global_area > 0);
  energy.local_area = e.local;
  energy.global_area = e.global;
}

double global_area_energy(const Membrane& membrane, const Positions& x) {
  const double a0 = membrane.reference.area;
  const double da = surface_area(membrane, x) - a0;
  return 0.5 * membrane.moduli.global_area * da * da / a0;
}

double bending_energy(const Membrane& membrane, const Positions& x) {
  double energy = 0;
  for (const HingeReference& e : membrane.reference.hinges) energy += 1 - cos_deviation(dihedral(e, x), e);
  return membrane.moduli.bending * energy;
}

// dE/dtheta = kb sin(theta - theta0), with the angle's gradient (Blondel & Karplus 1996, eq. 27):
//   dtheta/dxi = -|G|/|A|^2 A,   dtheta/dxl = |G|/|B|^2 B,
//   dtheta/dxj = (|G|/|A|^2 + F.G/(|A|^2 |G|)) A - H.G/(|B|^2 |G|) B,
//   dtheta/dxk = (H.G/(|B|^2 |G|) - |G|/|B|^2) B - F.G/(|A|^2 |G|) A.
double add_bending_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  const double kb = membrane.moduli.bending;
  double energy = 0;
  for (const HingeReference& e : membrane.reference.hinges) {
    const Dihedral d = dihedral(e, x);
    energy += 1 - cos_deviation(d, e);
    const double dE_dtheta = kb * sin_deviation(d, e);
    const double g_norm = d.g.norm();
    const double inv_a2 = 1 / d.a.squaredNorm(), inv_b2 = 1 / d.b.squaredNorm();
    const double fg = d.f.dot(d.g) / g_norm, hg = d.h.dot(d.g) / g_norm;
    const Vec3 a_term = (dE_dtheta * inv_a2) * d.a;
    const Vec3 b_term = (dE_dtheta * inv_b2) * d.b;
    forces.col(e.opposite0) += g_norm * a_term;
    forces.col(e.opposite1) -= g_norm * b_term;
    forces.col(e.v0) += -(g_norm + fg) * a_term + hg * b_term;
    forces.col(e.v1) += -(hg - g_norm) * b_term + fg * a_term;
  }
  return kb * energy;
}

}  // namespace plexus::membrane

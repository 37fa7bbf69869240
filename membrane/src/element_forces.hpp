// Private to the membrane library: the per-element kernels behind forces.hpp. One pass over the
// triangles computes any combination of the shear, area and volume terms (each term's force is a
// combination of the same two edge vectors, so the terms share the loads, the Gram matrix and the
// scatter); dupin.cpp has the pass over the hinges for bending.
//
// Layout: the elements are processed in blocks of `block` (4, one AVX register of doubles).
// A block gathers its node positions and reference data into lane arrays (structure of arrays
// on the stack), computes every lane with Eigen's packet math (vector sqrt and division, no
// calls), then scatters the node forces one element at a time (two elements of a block may share
// a node). The tail block repeats its last element in the unused lanes and drops them. Energy-only
// and force evaluations run the same lane code (their energies agree to rounding: the compiler
// may contract multiply-adds differently in each instantiation).
#pragma once
#include <algorithm>

#include "plexus/membrane/forces.hpp"

namespace plexus::membrane::detail {

constexpr int block = 4;
using Lanes = Eigen::Array<double, block, 1>;  // one value per element of a block

struct Vec3Lanes {
  Lanes x, y, z;
};
inline Vec3Lanes operator+(const Vec3Lanes& p, const Vec3Lanes& q) { return {p.x + q.x, p.y + q.y, p.z + q.z}; }
inline Vec3Lanes operator-(const Vec3Lanes& p, const Vec3Lanes& q) { return {p.x - q.x, p.y - q.y, p.z - q.z}; }
inline Vec3Lanes operator-(const Vec3Lanes& p) { return {-p.x, -p.y, -p.z}; }
inline Vec3Lanes operator*(const Lanes& s, const Vec3Lanes& p) { return {s * p.x, s * p.y, s * p.z}; }
inline Lanes dot(const Vec3Lanes& p, const Vec3Lanes& q) { return p.x * q.x + p.y * q.y + p.z * q.z; }
inline Vec3Lanes cross(const Vec3Lanes& p, const Vec3Lanes& q) {
  return {p.y * q.z - p.z * q.y, p.z * q.x - p.x * q.z, p.x * q.y - p.y * q.x};
}

// Node i of the contiguous x,y,z columns into lane l, and a lane's force added to node i.
inline void load_node(Vec3Lanes& p, int l, const double* __restrict x, int i) {
  p.x[l] = x[3 * i];
  p.y[l] = x[3 * i + 1];
  p.z[l] = x[3 * i + 2];
}
inline void add_to_node(double* __restrict f, int i, const Vec3Lanes& p, int l) {
  f[3 * i] += p.x[l];
  f[3 * i + 1] += p.y[l];
  f[3 * i + 2] += p.z[l];
}

// Sum over the lanes, in lane order.
inline double lane_sum(const Lanes& v) {
  double sum = 0;
  for (int l = 0; l < block; ++l) sum += v[l];
  return sum;
}

// 1 in the lanes [0, used), 0 in the padding.
inline Lanes used_lanes(int used) {
  Lanes mask;
  for (int l = 0; l < block; ++l) mask[l] = l < used ? 1.0 : 0.0;
  return mask;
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

// Energies of the selected triangle terms and, if Forces, their forces added into f. Per
// triangle, with e1 = x1 - x0, e2 = x2 - x0 and the Gram entries a = e1.e1, b = e1.e2, c = e2.e2,
// every term's energy except the volume's is a function of (a, b, c), so
//   dE/de1 = 2 E_a e1 + E_b e2,  dE/de2 = E_b e1 + 2 E_c e2,   (E_a = dE/da, ...)
// shear (skalak.cpp):  I1 = g11 a + 2 g12 b + g22 c - 2, I2 = (a c - b^2)/det M0 - 1, E = A0 W(I1, I2),
//                      E_a = A0 (W1 g11 + W2 c/det M0), E_b = 2 A0 (W1 g12 - W2 b/det M0),
//                      E_c = A0 (W1 g22 + W2 a/det M0)  (W1, W2 = dW/dI1, dW/dI2, moduli.hpp);
// area (dupin.cpp):    A_t = sqrt(a c - b^2)/2 (Lagrange's identity: a c - b^2 = |e1 x e2|^2),
//                      dA_t/d(a, b, c) = (c, -2 b, a)/(8 A_t), times dE/dA_t = kAl (A_t - A0_t)/A0_t + dE_At/dA.
// Volume, with p0 = x0 - r (r the origin node) and n = e1 x e2: the triangle's tetrahedron
// p0.(p1 x p2)/6 has the gradients (e2 x p0)/6 at x1, (p0 x e1)/6 at x2 and (n - e2 x p0 - p0 x e1)/6
// at x0. The forces are F1 = -dE/dx1, F2 = -dE/dx2 and F0 = -(F1 + F2) - dE_V/dV n/6.
template <bool Shear, bool Area, bool Volume, bool Forces>
TriangleEnergies triangle_terms(const Membrane& membrane, const double* __restrict x, double* __restrict f,
                                const TriangleCoefficients& k) {
  const Moduli& moduli = membrane.moduli;
  const bool skalak = moduli.shear_law == ShearLaw::skalak;
  const std::vector<TriangleReference>& triangles = membrane.reference.triangles;
  const int n = static_cast<int>(triangles.size());
  Lanes shear = Lanes::Zero(), local_area_sum = Lanes::Zero();
  for (int s = 0; s < n; s += block) {
    const int used = std::min(block, n - s);
    Vec3Lanes x0, x1, x2;
    Lanes g11, g12, g22, inv_det, area0;
    for (int l = 0; l < block; ++l) {
      const TriangleReference& t = triangles[s + std::min(l, used - 1)];
      load_node(x0, l, x, t.v[0]);
      load_node(x1, l, x, t.v[1]);
      load_node(x2, l, x, t.v[2]);
      g11[l] = t.g11;
      g12[l] = t.g12;
      g22[l] = t.g22;
      inv_det[l] = t.inv_det;
      area0[l] = t.area;
    }
    const Lanes mask = used_lanes(used);
    const Vec3Lanes e1 = x1 - x0, e2 = x2 - x0;
    const Lanes a = dot(e1, e1), b = dot(e1, e2), c = dot(e2, e2);
    Lanes dE_da = Lanes::Zero(), dE_db = Lanes::Zero(), dE_dc = Lanes::Zero();
    if constexpr (Shear) {
      const Lanes i1 = g11 * a + 2.0 * g12 * b + g22 * c - 2.0, i2 = (a * c - b * b) * inv_det - 1.0;
      Lanes w, w1, w2;
      if (skalak) {
        w = moduli.ks / 12 * (i1 * i1 + 2.0 * i1 - 2.0 * i2) + moduli.ka / 12 * i2 * i2;
        w1 = moduli.ks / 6 * (i1 + 1.0);
        w2 = moduli.ka / 6 * i2 - moduli.ks / 6;
      } else {
        const Lanes j2 = i2 + 1.0;  // (l1 l2)^2, the squared area ratio
        w = moduli.ks / 6 * (i1 + j2.inverse() - 1.0);
        w1 = Lanes::Constant(moduli.ks / 6);
        w2 = -moduli.ks / 6 / (j2 * j2);
      }
      shear += mask * area0 * w;
      if constexpr (Forces) {
        const Lanes w2_det = w2 * inv_det;
        dE_da = area0 * (w1 * g11 + w2_det * c);
        dE_db = 2.0 * area0 * (w1 * g12 - w2_det * b);
        dE_dc = area0 * (w1 * g22 + w2_det * a);
      }
    }
    if constexpr (Area) {
      const Lanes twice_area = (a * c - b * b).sqrt();
      const Lanes da = 0.5 * twice_area - area0;
      local_area_sum += mask * da * da / area0;
      if constexpr (Forces) {
        const Lanes dE_dA = (k.local_area * da / area0 + k.global_area) / (4.0 * twice_area);
        dE_da += dE_dA * c;
        dE_db -= 2.0 * dE_dA * b;
        dE_dc += dE_dA * a;
      }
    }
    if constexpr (Forces) {
      Vec3Lanes f1 = -((2.0 * dE_da) * e1 + dE_db * e2);
      Vec3Lanes f2 = -(dE_db * e1 + (2.0 * dE_dc) * e2);
      Vec3Lanes f0 = -(f1 + f2);
      if constexpr (Volume) {
        const Vec3Lanes p0 = {x0.x - k.origin.x(), x0.y - k.origin.y(), x0.z - k.origin.z()};
        const Vec3Lanes g1 = cross(e2, p0), g2 = cross(p0, e1);
        const Lanes cv = Lanes::Constant(k.volume);
        f1 = f1 - cv * g1;
        f2 = f2 - cv * g2;
        f0 = f0 - cv * (cross(e1, e2) - g1 - g2);
      }
      for (int l = 0; l < used; ++l) {
        const TriangleReference& t = triangles[s + l];
        add_to_node(f, t.v[0], f0, l);
        add_to_node(f, t.v[1], f1, l);
        add_to_node(f, t.v[2], f2, l);
      }
    }
  }
  return {lane_sum(shear), lane_sum(local_area_sum)};
}

// Total area A = sum_t |e1 x e2|/2 and enclosed volume V = sum_t p0.(e1 x e2)/6 (p0 = x0 - r,
// r = node 0), the totals the global-area and volume terms need before their forces.
struct SurfaceTotals {
  double area = 0, volume = 0;
};
inline SurfaceTotals surface_totals(const Membrane& membrane, const double* __restrict x) {
  const std::vector<TriangleReference>& triangles = membrane.reference.triangles;
  const int n = static_cast<int>(triangles.size());
  Lanes twice_area = Lanes::Zero(), six_volume = Lanes::Zero();
  for (int s = 0; s < n; s += block) {
    const int used = std::min(block, n - s);
    Vec3Lanes x0, x1, x2;
    for (int l = 0; l < block; ++l) {
      const TriangleReference& t = triangles[s + std::min(l, used - 1)];
      load_node(x0, l, x, t.v[0]);
      load_node(x1, l, x, t.v[1]);
      load_node(x2, l, x, t.v[2]);
    }
    const Lanes mask = used_lanes(used);
    const Vec3Lanes normal = cross(x1 - x0, x2 - x0);
    const Vec3Lanes p0 = {x0.x - x[0], x0.y - x[1], x0.z - x[2]};
    twice_area += mask * dot(normal, normal).sqrt();
    six_volume += mask * dot(p0, normal);
  }
  return {0.5 * lane_sum(twice_area), lane_sum(six_volume) / 6};
}

}  // namespace plexus::membrane::detail

// Wall distance, cell-wall repulsion and the nodes-in-solid count (contact.hpp).
#include "plexus/fluid/contact.hpp"

#include <algorithm>
#include <cmath>

namespace plexus::fluid {
namespace {

constexpr double far = 1e12;  // "no feature": larger than any squared distance on a 4096^3 box

// Squared Euclidean distance transform of one line (Felzenszwalb & Huttenlocher, Theory of
// Computing 8 (2012) 415, algorithm DT(f)): d[q] = min_p (q - p)^2 + f[p].
void distance_1d(const double* f, int n, double* d, int* v, double* z) {
  const auto cut = [&](int q, int p) { return ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p)); };
  int k = 0;
  v[0] = 0;
  z[0] = -far;  // |cut| <= far / 2 for f in [0, far]: the first parabola is never removed
  z[1] = far;
  for (int q = 1; q < n; ++q) {
    double s = cut(q, v[k]);
    while (s <= z[k]) s = cut(q, v[--k]);
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = far;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const double r = q - v[k];
    d[q] = r * r + f[v[k]];
  }
}

}  // namespace

std::vector<double> squared_distance_transform(const std::vector<std::uint8_t>& feature, const std::array<int, 3>& n) {
  const std::size_t cells = feature.size();
  std::vector<double> d(cells);
  for (std::size_t c = 0; c < cells; ++c) d[c] = feature[c] ? 0.0 : far;
  const int longest = std::max({n[0], n[1], n[2]});
  std::vector<double> line(longest), out(longest), z(longest + 1);
  std::vector<int> v(longest);
  const std::array<std::size_t, 3> stride{1, std::size_t(n[0]), std::size_t(n[0]) * n[1]};
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    for (int j = 0; j < n[b]; ++j)
      for (int i = 0; i < n[a]; ++i) {
        const std::size_t base = i * stride[a] + j * stride[b];
        for (int q = 0; q < n[axis]; ++q) line[q] = d[base + q * stride[axis]];
        distance_1d(line.data(), n[axis], out.data(), v.data(), z.data());
        for (int q = 0; q < n[axis]; ++q) d[base + q * stride[axis]] = std::min(out[q], far);
      }
  }
  return d;
}

namespace {

bool is_wall(BoundaryKind k) { return k == BoundaryKind::Wall || k == BoundaryKind::MovingWall; }

// Is lattice cell (x, y, z), possibly outside the box, solid? Outside: wrapped across periodic
// faces, solid beyond wall faces, the edge cell continued beyond the inlet and outlet.
bool solid_at(const Geometry& g, std::array<int, 3> c) {
  const std::array<int, 3> n{g.nx, g.ny, g.nz};
  for (int a = 0; a < 3; ++a) {
    if (c[a] >= 0 && c[a] < n[a]) continue;
    const FaceBoundary& face = g.faces[2 * a + (c[a] < 0 ? 0 : 1)];
    if (face.kind == BoundaryKind::Periodic) {
      c[a] %= n[a];
      if (c[a] < 0) c[a] += n[a];
    } else if (is_wall(face.kind)) {
      return true;
    } else {
      c[a] = std::clamp(c[a], 0, n[a] - 1);
    }
  }
  return g.is_solid(c[0], c[1], c[2]);
}

}  // namespace

WallDistance::WallDistance(const Geometry& g, double reach) {
  pad_ = static_cast<int>(std::ceil(reach)) + 2;
  n_ = {g.nx + 2 * pad_, g.ny + 2 * pad_, g.nz + 2 * pad_};
  const std::size_t cells = std::size_t(n_[0]) * n_[1] * n_[2];
  std::vector<std::uint8_t> solid(cells), fluid(cells);
  for (int k = 0; k < n_[2]; ++k)
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i) {
        const std::size_t c = i + std::size_t(n_[0]) * (j + std::size_t(n_[1]) * k);
        solid[c] = solid_at(g, {i - pad_, j - pad_, k - pad_});
        fluid[c] = !solid[c];
      }
  const std::vector<double> to_solid = squared_distance_transform(solid, n_);
  const std::vector<double> to_fluid = squared_distance_transform(fluid, n_);
  value_.resize(cells);
  const double cap = pad_;
  for (std::size_t c = 0; c < cells; ++c) {
    const double d = solid[c] ? -(std::sqrt(to_fluid[c]) - 0.5) : std::sqrt(to_solid[c]) - 0.5;
    value_[c] = static_cast<float>(std::clamp(d, -cap, cap));
  }
}

double WallDistance::at(const double* X, std::array<double, 3>* gradient) const {
  std::array<int, 3> i0{};
  std::array<double, 3> f{};
  for (int a = 0; a < 3; ++a) {
    const double s = X[a] + pad_;
    i0[a] = std::clamp(static_cast<int>(std::floor(s)), 0, n_[a] - 2);
    f[a] = s - i0[a];
  }
  const std::size_t sx = 1, sy = n_[0], sz = std::size_t(n_[0]) * n_[1];
  const std::size_t base = i0[0] + sy * i0[1] + sz * i0[2];
  double v[2][2][2];
  for (int c = 0; c < 2; ++c)
    for (int b = 0; b < 2; ++b)
      for (int a = 0; a < 2; ++a) v[c][b][a] = value_[base + a * sx + b * sy + c * sz];
  const auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  double yz[2][2], dx_yz[2][2];
  for (int c = 0; c < 2; ++c)
    for (int b = 0; b < 2; ++b) {
      yz[c][b] = lerp(v[c][b][0], v[c][b][1], f[0]);
      dx_yz[c][b] = v[c][b][1] - v[c][b][0];
    }
  const double z0 = lerp(yz[0][0], yz[0][1], f[1]), z1 = lerp(yz[1][0], yz[1][1], f[1]);
  if (gradient) {
    (*gradient)[0] = lerp(lerp(dx_yz[0][0], dx_yz[0][1], f[1]), lerp(dx_yz[1][0], dx_yz[1][1], f[1]), f[2]);
    (*gradient)[1] = lerp(yz[0][1] - yz[0][0], yz[1][1] - yz[1][0], f[2]);
    (*gradient)[2] = z1 - z0;
  }
  return lerp(z0, z1, f[2]);
}

double add_wall_forces(const WallDistance& distance, const WallRepulsion& r, std::span<const double> positions,
                       std::span<double> forces) {
  double total = 0;
  if (distance.empty() || !(r.range > 0) || !(r.strength > 0)) return 0;
  for (std::size_t p = 0; p + 2 < positions.size(); p += 3) {
    std::array<double, 3> grad;
    const double d = distance.at(&positions[p], &grad);
    if (d >= r.range) continue;
    const double norm = std::sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]);
    if (!(norm > 1e-12)) continue;
    const double magnitude = r.strength * (r.range / std::max(d, 0.1 * r.range) - 1.0);
    for (int a = 0; a < 3; ++a) forces[p + a] += magnitude * grad[a] / norm;
    total += magnitude;
  }
  return total;
}

namespace {

// m = J^-1 (the adjugate over the determinant; zero where J is singular).
void inverse3(const double J[3][3], double m[3][3]) {
  const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                     J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      const int a1 = (b + 1) % 3, a2 = (b + 2) % 3, b1 = (a + 1) % 3, b2 = (a + 2) % 3;
      m[a][b] = std::abs(det) > 1e-300 ? (J[a1][b1] * J[a2][b2] - J[a1][b2] * J[a2][b1]) / det : 0.0;
    }
}

void cross(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

}  // namespace

std::size_t hold_off_walls(const WallDistance& distance, double gap, std::span<const double> positions,
                           std::span<const std::size_t> cell_nodes, std::span<double> velocities) {
  std::size_t held = 0, first = 0;
  struct Contact {
    double n[3], rn[3], Jrn[3], mass, impulse;  // normal, r x n, J^-1 (r x n), 1 / (n.(dV + dW x r) per impulse)
    std::size_t node;
  };
  std::vector<Contact> contacts;
  for (const std::size_t count : cell_nodes) {
    const std::size_t begin = first;
    first += count;
    contacts.clear();
    for (std::size_t i = begin; i < first; ++i) {
      std::array<double, 3> g;
      if (distance.at(&positions[3 * i], &g) >= gap) continue;
      const double norm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
      if (norm > 1e-12) contacts.push_back({{g[0] / norm, g[1] / norm, g[2] / norm}, {}, {}, 0, 0, i});
    }
    if (contacts.empty()) continue;
    double c[3] = {0, 0, 0}, J[3][3] = {}, Jinv[3][3];
    for (std::size_t i = begin; i < first; ++i)
      for (int a = 0; a < 3; ++a) c[a] += positions[3 * i + a] / static_cast<double>(count);
    for (std::size_t i = begin; i < first; ++i) {
      const double r[3] = {positions[3 * i] - c[0], positions[3 * i + 1] - c[1], positions[3 * i + 2] - c[2]};
      const double rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) J[a][b] += (a == b ? rr : 0.0) - r[a] * r[b];
    }
    inverse3(J, Jinv);
    for (Contact& k : contacts) {
      const double* x = &positions[3 * k.node];
      const double r[3] = {x[0] - c[0], x[1] - c[1], x[2] - c[2]};
      cross(r, k.n, k.rn);
      double m = 1.0 / static_cast<double>(count);
      for (int a = 0; a < 3; ++a) {
        k.Jrn[a] = Jinv[a][0] * k.rn[0] + Jinv[a][1] * k.rn[1] + Jinv[a][2] * k.rn[2];
        m += k.rn[a] * k.Jrn[a];
      }
      k.mass = 1.0 / m;
    }
    // Sequential impulses (projected Gauss-Seidel on the contact impulses, each >= 0; Catto, GDC
    // 2005): the rigid velocity (V, W) of the least kinetic energy (unit node masses) that leaves no
    // contact node approaching its wall, n.(u_i + V + W x r_i) >= 0.
    double V[3] = {0, 0, 0}, W[3] = {0, 0, 0};
    for (int sweep = 0; sweep < 50; ++sweep) {
      double change = 0;
      for (Contact& k : contacts) {
        const double* u = &velocities[3 * k.node];
        double approach = 0;  // n.(u + V + W x r) = n.(u + V) + W.(r x n)
        for (int a = 0; a < 3; ++a) approach += k.n[a] * (u[a] + V[a]) + W[a] * k.rn[a];
        const double impulse = std::max(k.impulse - approach * k.mass, 0.0), d = impulse - k.impulse;
        k.impulse = impulse;
        for (int a = 0; a < 3; ++a) {
          V[a] += d * k.n[a] / static_cast<double>(count);
          W[a] += d * k.Jrn[a];
        }
        change = std::max(change, std::abs(d));
      }
      if (change < 1e-15) break;
    }
    bool moved = false;
    for (const Contact& k : contacts) moved |= k.impulse > 0;
    if (!moved) continue;
    held += contacts.size();
    for (std::size_t i = begin; i < first; ++i) {
      const double r[3] = {positions[3 * i] - c[0], positions[3 * i + 1] - c[1], positions[3 * i + 2] - c[2]};
      double wr[3];
      cross(W, r, wr);
      for (int a = 0; a < 3; ++a) velocities[3 * i + a] += V[a] + wr[a];
    }
  }
  return held;
}

std::vector<double> gram_row_sums(DeltaKernel kernel, std::span<const double> positions,
                                  std::span<const std::size_t> cell_nodes) {
  const int width = stencil_width(kernel);
  const double s = half_width(kernel);
  std::vector<double> sums(positions.size() / 3, 0.0);
  std::size_t first = 0;
  std::vector<double> density;
  for (const std::size_t count : cell_nodes) {
    const std::span<const double> x = positions.subspan(3 * first, 3 * count);
    int lo[3], n[3];
    for (int a = 0; a < 3; ++a) {
      double m = 1e300, M = -1e300;
      for (std::size_t i = 0; i < count; ++i) m = std::min(m, x[3 * i + a]), M = std::max(M, x[3 * i + a]);
      lo[a] = static_cast<int>(std::floor(m - s)) + 1;
      n[a] = static_cast<int>(std::floor(M - s)) + width - lo[a] + 1;
    }
    density.assign(static_cast<std::size_t>(n[0]) * n[1] * n[2], 0.0);
    // pass 0: density(x) = sum_j D(x - X_j); pass 1: g_i = sum_x D(x - X_i) density(x)
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < count; ++i) {
        int base[3];
        double w[3][8];
        for (int a = 0; a < 3; ++a) {
          base[a] = static_cast<int>(std::floor(x[3 * i + a] - s)) + 1;
          for (int m = 0; m < width; ++m) w[a][m] = delta_1d(kernel, x[3 * i + a] - (base[a] + m));
        }
        double g = 0;
        for (int c = 0; c < width; ++c)
          for (int b = 0; b < width; ++b)
            for (int a = 0; a < width; ++a) {
              const std::size_t cell = (base[0] + a - lo[0]) + n[0] * ((base[1] + b - lo[1]) + n[1] * (std::size_t)(base[2] + c - lo[2]));
              const double weight = w[0][a] * w[1][b] * w[2][c];
              if (pass == 0)
                density[cell] += weight;
              else
                g += weight * density[cell];
            }
        if (pass == 1) sums[first + i] = g;
      }
    first += count;
  }
  return sums;
}

std::size_t points_in_solid(const Geometry& g, std::span<const double> positions) {
  std::size_t inside = 0;
  for (std::size_t p = 0; p + 2 < positions.size(); p += 3) {
    const std::array<int, 3> c{static_cast<int>(std::lround(positions[p])), static_cast<int>(std::lround(positions[p + 1])),
                               static_cast<int>(std::lround(positions[p + 2]))};
    inside += solid_at(g, c);
  }
  return inside;
}

}  // namespace plexus::fluid

// Poiseuille-type inlet profile: -lap2 u = 1 on the fluid cells of the x = 0 plane (see inlet.hpp).
#include "plexus/fluid/inlet.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "plexus/common/error.hpp"

namespace plexus::fluid {

namespace {

// One row of the discrete operator: diag u_P - sum_k coef_k u_{nb_k} = 1.
struct Row {
  std::size_t cell;
  double diag = 0;
  int count = 0;
  std::size_t nb[4];
  double coef[4];
};

struct Plane {
  int n[2];          // ny, nz
  bool periodic[2];  // y, z
  std::vector<std::uint8_t> fluid;
  std::size_t index(int y, int z) const { return static_cast<std::size_t>(y) + static_cast<std::size_t>(n[0]) * z; }
};

// The neighbour of (y, z) one cell along axis a in direction d (-1 or +1), or -1 for a wall.
long neighbour(const Plane& p, int y, int z, int a, int d) {
  int c[2] = {y, z};
  c[a] += d;
  if (c[a] < 0 || c[a] >= p.n[a]) {
    if (!p.periodic[a]) return -1;
    c[a] = (c[a] + p.n[a]) % p.n[a];
  }
  const std::size_t i = p.index(c[0], c[1]);
  return p.fluid[i] ? static_cast<long>(i) : -1;
}

// Shortley-Weller rows: along each axis, a wall neighbour sits at h = 1/2, a fluid one at h = 1;
// u'' ~ 2 / (hL + hR) [(uL - uP) / hL + (uR - uP) / hR] with u = 0 on the wall.
std::vector<Row> assemble(const Plane& p, const std::vector<int>& label, int openings, bool& every_opening_walled) {
  std::vector<Row> rows;
  std::vector<std::uint8_t> has_wall(static_cast<std::size_t>(openings), 0);
  for (int z = 0; z < p.n[1]; ++z)
    for (int y = 0; y < p.n[0]; ++y) {
      const std::size_t P = p.index(y, z);
      if (!p.fluid[P]) continue;
      Row r;
      r.cell = P;
      for (int a = 0; a < 2; ++a) {
        const long L = neighbour(p, y, z, a, -1), R = neighbour(p, y, z, a, +1);
        const double hL = L < 0 ? 0.5 : 1.0, hR = R < 0 ? 0.5 : 1.0;
        const double s = 2.0 / (hL + hR);
        r.diag += s * (1.0 / hL + 1.0 / hR);
        if (L < 0 || R < 0) has_wall[label[P]] = 1;
        for (auto [nb, h] : {std::pair{L, hL}, std::pair{R, hR}}) {
          if (nb < 0) continue;
          if (static_cast<std::size_t>(nb) == P) {
            r.diag -= s / h;  // an axis of one cell wrapping onto itself
          } else {
            r.nb[r.count] = static_cast<std::size_t>(nb);
            r.coef[r.count++] = s / h;
          }
        }
      }
      rows.push_back(r);
    }
  every_opening_walled = std::all_of(has_wall.begin(), has_wall.end(), [](std::uint8_t w) { return w != 0; });
  return rows;
}

// Connected openings of the plane (4-connectivity, periodic faces wrap); label -1 on solid.
int label_openings(const Plane& p, std::vector<int>& label) {
  label.assign(p.fluid.size(), -1);
  int openings = 0;
  std::vector<std::size_t> front;
  for (std::size_t seed = 0; seed < p.fluid.size(); ++seed) {
    if (!p.fluid[seed] || label[seed] >= 0) continue;
    label[seed] = openings;
    front.push_back(seed);
    while (!front.empty()) {
      const std::size_t c = front.back();
      front.pop_back();
      const int y = static_cast<int>(c % p.n[0]), z = static_cast<int>(c / p.n[0]);
      for (int a = 0; a < 2; ++a)
        for (int d : {-1, 1}) {
          const long nb = neighbour(p, y, z, a, d);
          if (nb >= 0 && label[nb] < 0) {
            label[nb] = openings;
            front.push_back(static_cast<std::size_t>(nb));
          }
        }
    }
    ++openings;
  }
  return openings;
}

// SOR with the relaxation factor of the bounding box's slowest Jacobi mode
// (Young: omega = 2 / (1 + sqrt(1 - rho_J^2))), until the residual is below 1e-11.
void solve(const std::vector<Row>& rows, const Plane& p, std::vector<double>& u) {
  double lambda = 0;  // smallest eigenvalue of -lap2 on the bounding box, walled axes only
  for (int a = 0; a < 2; ++a)
    if (!p.periodic[a]) lambda += std::pow(std::numbers::pi / p.n[a], 2);
  const double rho = std::max(0.0, 1.0 - lambda / 4.0);
  const double omega = 2.0 / (1.0 + std::sqrt(1.0 - rho * rho));
  constexpr double tolerance = 1e-11;
  constexpr int max_sweeps = 1000000;
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    for (const Row& r : rows) {
      double sum = 1.0;
      for (int k = 0; k < r.count; ++k) sum += r.coef[k] * u[r.nb[k]];
      u[r.cell] += omega * (sum / r.diag - u[r.cell]);
    }
    if (sweep % 16 != 15) continue;
    double residual = 0;
    for (const Row& r : rows) {
      double sum = 1.0 - r.diag * u[r.cell];
      for (int k = 0; k < r.count; ++k) sum += r.coef[k] * u[r.nb[k]];
      residual = std::max(residual, std::abs(sum));
    }
    if (residual < tolerance) return;
  }
  throw Error("inlet profile: SOR did not converge in " + std::to_string(max_sweeps) + " sweeps",
              "report this geometry; the inlet plane is " + std::to_string(p.n[0]) + " x " + std::to_string(p.n[1]));
}

}  // namespace

InletProfile poiseuille_inlet_profile(const Geometry& g, OpeningScaling scaling) {
  Plane p{{g.ny, g.nz},
          {g.face(Face::YMin).kind == BoundaryKind::Periodic, g.face(Face::ZMin).kind == BoundaryKind::Periodic},
          {}};
  p.fluid.resize(static_cast<std::size_t>(g.ny) * g.nz);
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y) p.fluid[p.index(y, z)] = !g.is_solid(0, y, z);

  InletProfile profile;
  std::vector<int> label;
  profile.openings = label_openings(p, label);
  if (profile.openings == 0)
    throw Error("inlet plane x = 0 has no fluid cell", "open the geometry at XMin or move the inlet");
  bool walled = false;
  const std::vector<Row> rows = assemble(p, label, profile.openings, walled);
  if (!walled)
    throw Error("an opening of the inlet plane touches no wall (periodic in y and z)",
                "a Poiseuille inlet needs walls around its cross-section; use Periodic ends or add walls");

  profile.u.assign(p.fluid.size(), 0.0);
  solve(rows, p, profile.u);

  std::vector<double> peak(static_cast<std::size_t>(profile.openings), 0.0);
  for (std::size_t i = 0; i < label.size(); ++i)
    if (label[i] >= 0) peak[label[i]] = std::max(peak[label[i]], profile.u[i]);
  const double global_peak = *std::max_element(peak.begin(), peak.end());
  for (std::size_t i = 0; i < label.size(); ++i)
    if (label[i] >= 0) profile.u[i] /= scaling == OpeningScaling::EqualPeak ? peak[label[i]] : global_peak;
  return profile;
}

void set_inlet_profile(Geometry& g, OpeningScaling scaling) {
  g.inlet_profile.clear();
  if (g.face(Face::XMin).kind == BoundaryKind::VelocityInlet) g.inlet_profile = poiseuille_inlet_profile(g, scaling).u;
}

}  // namespace plexus::fluid

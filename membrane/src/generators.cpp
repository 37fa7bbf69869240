#include "plexus/membrane/generators.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <unordered_map>

#include "plexus/common/error.hpp"

namespace plexus::membrane {
namespace {

constexpr int kMaxSubdivisions = 8;  // 655362 nodes

std::string number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void check_subdivisions(int subdivisions) {
  if (subdivisions < 0 || subdivisions > kMaxSubdivisions) {
    throw Error("icosphere subdivisions = " + std::to_string(subdivisions) + " is out of range",
                "use 0 .. " + std::to_string(kMaxSubdivisions) +
                    " (nodes = 10 * 4^subdivisions + 2: 3 -> 642, 4 -> 2562)");
  }
}

void check_length(const char* what, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw Error(std::string(what) + " = " + number(value) + " m is not a positive length",
                std::string("give ") + what + " > 0 in metres");
  }
}

// Unit icosphere: the regular icosahedron with two corners on the z axis (poles) and two rings of
// five at z = +-1/sqrt(5), each triangle split into four through its edge midpoints, midpoints
// pushed onto the sphere. Midpoints between the rings lie on z = 0, so from one subdivision on a
// ring of nodes sits on the equator.
Mesh unit_icosphere(int subdivisions) {
  const double pi = std::acos(-1.0);
  const double h = 1.0 / std::sqrt(5.0), s = 2.0 / std::sqrt(5.0);
  std::vector<Vec3> nodes = {{0, 0, 1}};
  for (int k = 0; k < 5; ++k) nodes.emplace_back(s * std::cos(2 * pi * k / 5), s * std::sin(2 * pi * k / 5), h);
  for (int k = 0; k < 5; ++k) {
    nodes.emplace_back(s * std::cos(2 * pi * (k + 0.5) / 5), s * std::sin(2 * pi * (k + 0.5) / 5), -h);
  }
  nodes.emplace_back(0, 0, -1);
  std::vector<std::array<int, 3>> triangles;
  for (int k = 0; k < 5; ++k) {
    const int upper = 1 + k, upper_next = 1 + (k + 1) % 5, lower = 6 + k, lower_next = 6 + (k + 1) % 5;
    triangles.push_back({0, upper, upper_next});
    triangles.push_back({upper, lower, upper_next});
    triangles.push_back({upper_next, lower, lower_next});
    triangles.push_back({11, lower_next, lower});
  }

  for (int level = 0; level < subdivisions; ++level) {
    std::unordered_map<long long, int> midpoint_of;  // key lo * n + hi of the undirected edge
    const long long n = static_cast<long long>(nodes.size());
    auto midpoint = [&](int a, int b) {
      const long long key = std::min(a, b) * n + std::max(a, b);
      const auto [it, inserted] = midpoint_of.try_emplace(key, static_cast<int>(nodes.size()));
      if (inserted) nodes.push_back((nodes[a] + nodes[b]).normalized());
      return it->second;
    };
    std::vector<std::array<int, 3>> finer;
    finer.reserve(4 * triangles.size());
    for (const auto& [a, b, c] : triangles) {
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      finer.push_back({a, ab, ca});
      finer.push_back({b, bc, ab});
      finer.push_back({c, ca, bc});
      finer.push_back({ab, bc, ca});
    }
    triangles = std::move(finer);
  }

  Mesh mesh;
  mesh.vertices.resize(3, static_cast<Eigen::Index>(nodes.size()));
  for (std::size_t i = 0; i < nodes.size(); ++i) mesh.vertices.col(static_cast<Eigen::Index>(i)) = nodes[i];
  mesh.triangles = std::move(triangles);
  return mesh;
}

}  // namespace

Mesh icosphere(int subdivisions, double radius) {
  check_subdivisions(subdivisions);
  check_length("icosphere radius", radius);
  Mesh mesh = unit_icosphere(subdivisions);
  mesh.vertices *= radius;
  return mesh;
}

Mesh evans_fung_rbc(int subdivisions, double R0) {
  check_subdivisions(subdivisions);
  check_length("Evans-Fung radius R0", R0);
  // Evans & Fung 1972, shape coefficients of the mean human red cell.
  constexpr double C0 = 0.207161, C2 = 2.002558, C4 = -1.122762;
  Mesh mesh = unit_icosphere(subdivisions);
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i) {
    auto x = mesh.vertices.col(i);
    // On the unit sphere |z| = sqrt(1 - rho^2), so z (R0/2) P(rho^2) is the Evans-Fung height.
    const double rho2 = std::min(x.x() * x.x() + x.y() * x.y(), 1.0);
    const double z = 0.5 * R0 * x.z() * (C0 + C2 * rho2 + C4 * rho2 * rho2);
    x.x() *= R0;
    x.y() *= R0;
    x.z() = z;
  }
  return mesh;
}

Mesh zebrafish_rbc(int subdivisions, double long_axis, double short_axis, double thickness) {
  check_subdivisions(subdivisions);
  check_length("zebrafish red cell long axis", long_axis);
  check_length("zebrafish red cell short axis", short_axis);
  check_length("zebrafish red cell thickness", thickness);
  if (short_axis > long_axis || thickness > short_axis) {
    throw Error("zebrafish red cell axes " + number(long_axis) + ", " + number(short_axis) +
                    ", " + number(thickness) +
                    " m are not ordered long >= short >= thickness",
                "give the long axis (x), the short axis (y) and the thickness (z) in that order");
  }
  Mesh mesh = unit_icosphere(subdivisions);
  mesh.vertices = Eigen::Vector3d(long_axis / 2, short_axis / 2, thickness / 2).asDiagonal() * mesh.vertices;
  return mesh;
}

void transform(Mesh& mesh, const Eigen::Matrix3d& rotation, const Vec3& translation, double scale) {
  constexpr double tolerance = 1e-9;
  if (!((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < tolerance) ||
      !(std::abs(rotation.determinant() - 1.0) < tolerance)) {
    throw Error("the placement matrix is not a proper rotation (R^T R = I, det R = +1 to 1e-9)",
                "give a rotation matrix, e.g. from Eigen::AngleAxisd; a reflection would turn the "
                "mesh inside out");
  }
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw Error("mesh scale = " + number(scale) + " is not positive", "give a scale > 0");
  }
  if (!translation.allFinite()) {
    throw Error("mesh translation is not finite", "give a finite translation in metres");
  }
  mesh.vertices = ((scale * rotation) * mesh.vertices).colwise() + translation;
}

}  // namespace plexus::membrane

// Checks on any Geometry: face consistency and inlet-to-outlet connectivity.
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/fluid/shapes.hpp"

namespace plexus::fluid {

namespace {

const char* face_name(int f) {
  static const char* names[] = {"XMin", "XMax", "YMin", "YMax", "ZMin", "ZMax"};
  return names[f];
}

}  // namespace

void check_faces(const Geometry& g) {
  if (g.nx <= 0 || g.ny <= 0 || g.nz <= 0 ||
      g.solid.size() != static_cast<std::size_t>(g.nx) * g.ny * g.nz)
    throw Error("geometry of " + std::to_string(g.nx) + " x " + std::to_string(g.ny) + " x " + std::to_string(g.nz) +
                    " cells with " + std::to_string(g.solid.size()) + " solid flags",
                "build the geometry with a generator of shapes.hpp or mask.hpp");
  for (int axis = 0; axis < 3; ++axis) {
    const bool lo = g.faces[2 * axis].kind == BoundaryKind::Periodic;
    const bool hi = g.faces[2 * axis + 1].kind == BoundaryKind::Periodic;
    if (lo != hi)
      throw Error(std::string("face ") + face_name(lo ? 2 * axis : 2 * axis + 1) + " is Periodic but " +
                      face_name(lo ? 2 * axis + 1 : 2 * axis) + " is not",
                  "make both faces of the axis Periodic, or neither");
  }
  for (int f = 0; f < 6; ++f) {
    const BoundaryKind k = g.faces[f].kind;
    if (k == BoundaryKind::VelocityInlet && f != static_cast<int>(Face::XMin))
      throw Error(std::string("VelocityInlet on face ") + face_name(f), "put the inlet on XMin (flow along +x)");
    if (k == BoundaryKind::Outlet && f != static_cast<int>(Face::XMax))
      throw Error(std::string("Outlet on face ") + face_name(f), "put the outlet on XMax (flow along +x)");
  }
}

bool inlet_reaches_outlet(const Geometry& g) {
  const bool wrap_y = g.face(Face::YMin).kind == BoundaryKind::Periodic;
  const bool wrap_z = g.face(Face::ZMin).kind == BoundaryKind::Periodic;
  std::vector<std::uint8_t> seen(g.solid.size(), 0);
  std::vector<std::size_t> front;
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      if (!g.is_solid(0, y, z)) {
        seen[g.index(0, y, z)] = 1;
        front.push_back(g.index(0, y, z));
      }
  const std::size_t sx = 1, sy = static_cast<std::size_t>(g.nx), sz = sy * g.ny;
  auto visit = [&](std::size_t c) {
    if (!g.solid[c] && !seen[c]) {
      seen[c] = 1;
      front.push_back(c);
    }
  };
  while (!front.empty()) {
    const std::size_t c = front.back();
    front.pop_back();
    const int x = static_cast<int>(c % sy), y = static_cast<int>((c / sy) % g.ny), z = static_cast<int>(c / sz);
    if (x == g.nx - 1) return true;
    if (x > 0) visit(c - sx);
    visit(c + sx);
    if (y > 0) visit(c - sy);
    else if (wrap_y) visit(c + (g.ny - 1) * sy);
    if (y < g.ny - 1) visit(c + sy);
    else if (wrap_y) visit(c - (g.ny - 1) * sy);
    if (z > 0) visit(c - sz);
    else if (wrap_z) visit(c + (g.nz - 1) * sz);
    if (z < g.nz - 1) visit(c + sz);
    else if (wrap_z) visit(c - (g.nz - 1) * sz);
  }
  return false;
}

}  // namespace plexus::fluid

// The fluid domain on the lattice: which cells are solid, and what each face of the box is.
// All values here are in lattice units. Built by the generators in shapes.hpp / mask.hpp,
// consumed by the solver (solver.hpp) and the immersed boundary (ibm.hpp).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace plexus::fluid {

enum class Face : int { XMin = 0, XMax, YMin, YMax, ZMin, ZMax };

enum class BoundaryKind : std::uint8_t {
  Periodic,       // wraps to the opposite face (both faces of an axis must be Periodic)
  Wall,           // halfway bounce-back, wall half a cell outside the last fluid layer
  MovingWall,     // halfway bounce-back with wall velocity (Couette, shear flow)
  VelocityInlet,  // Poiseuille-type profile over the open cross-section (only on XMin)
  Outlet,         // zero normal gradient (only on XMax)
};

struct FaceBoundary {
  BoundaryKind kind = BoundaryKind::Wall;
  std::array<double, 3> wall_velocity{0, 0, 0};  // MovingWall, lattice units
  double peak_velocity = 0;                      // VelocityInlet: maximum of the profile, lattice units
};

struct Geometry {
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::uint8_t> solid;  // 1 = solid, 0 = fluid; index x + nx * (y + ny * z)
  std::array<FaceBoundary, 6> faces;
  // VelocityInlet only: the profile over the XMin plane, ny * nz values indexed y + ny * z,
  // normalised to a maximum of 1 and 0 on solid cells (filled by the generators in inlet.hpp).
  std::vector<double> inlet_profile;
  // Physical placement, for output only: lattice node (0,0,0) sits at origin (m); spacing dx (m).
  std::array<double, 3> origin{0, 0, 0};
  double dx = 1;

  std::size_t index(int x, int y, int z) const {
    return static_cast<std::size_t>(x) + static_cast<std::size_t>(nx) * (static_cast<std::size_t>(y) + static_cast<std::size_t>(ny) * z);
  }
  bool is_solid(int x, int y, int z) const { return solid[index(x, y, z)] != 0; }
  FaceBoundary& face(Face f) { return faces[static_cast<int>(f)]; }
  const FaceBoundary& face(Face f) const { return faces[static_cast<int>(f)]; }
  std::size_t cell_count() const { return solid.size(); }
  std::size_t fluid_count() const {
    std::size_t n = 0;
    for (auto s : solid) n += (s == 0);
    return n;
  }
  double fluid_fraction() const { return solid.empty() ? 0.0 : double(fluid_count()) / double(solid.size()); }
};

}  // namespace plexus::fluid

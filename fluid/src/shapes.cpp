// Analytic domains: plates, duct, box, pillar arrays.
#include "plexus/fluid/shapes.hpp"

#include <cmath>
#include <string>

#include "plexus/common/error.hpp"
#include "plexus/fluid/inlet.hpp"

namespace plexus::fluid {

namespace {

FaceBoundary of_kind(BoundaryKind kind) {
  FaceBoundary f;
  f.kind = kind;
  return f;
}

Geometry empty_box(BoxSize size, const FlowEnds& ends) {
  if (size.nx <= 0 || size.ny <= 0 || size.nz <= 0)
    throw Error("box of " + std::to_string(size.nx) + " x " + std::to_string(size.ny) + " x " +
                    std::to_string(size.nz) + " cells",
                "give every dimension at least one cell");
  Geometry g;
  g.nx = size.nx;
  g.ny = size.ny;
  g.nz = size.nz;
  g.solid.assign(static_cast<std::size_t>(size.nx) * size.ny * size.nz, 0);
  for (auto& f : g.faces) f = of_kind(BoundaryKind::Wall);
  g.face(Face::XMin) = ends.x_min;
  g.face(Face::XMax) = ends.x_max;
  return g;
}

Geometry finish(Geometry g) {
  check_faces(g);
  set_inlet_profile(g);
  return g;
}

// Distance along a periodic axis of length n: the nearest image.
double nearest_image(double d, int n, bool periodic) {
  if (periodic) d -= n * std::round(d / n);
  return d;
}

}  // namespace

FlowEnds periodic_ends() { return {of_kind(BoundaryKind::Periodic), of_kind(BoundaryKind::Periodic)}; }

FlowEnds inlet_outlet_ends(double peak_velocity) {
  FlowEnds ends{of_kind(BoundaryKind::VelocityInlet), of_kind(BoundaryKind::Outlet)};
  ends.x_min.peak_velocity = peak_velocity;
  return ends;
}

Geometry plate_channel(BoxSize size, Axis wall_normal, const FlowEnds& ends) {
  if (wall_normal == Axis::X)
    throw Error("plate channel with plates normal to x, the flow direction", "put the plates normal to y or z");
  Geometry g = empty_box(size, ends);
  const bool walls_at_z = wall_normal == Axis::Z;
  g.face(walls_at_z ? Face::YMin : Face::ZMin) = of_kind(BoundaryKind::Periodic);
  g.face(walls_at_z ? Face::YMax : Face::ZMax) = of_kind(BoundaryKind::Periodic);
  return finish(std::move(g));
}

Geometry rectangular_duct(BoxSize size, const FlowEnds& ends) { return finish(empty_box(size, ends)); }

Geometry closed_box(BoxSize size) {
  return finish(empty_box(size, {of_kind(BoundaryKind::Wall), of_kind(BoundaryKind::Wall)}));
}

std::vector<Pillar> staggered_pillars(int columns, int rows, double pitch_x, double pitch_y, double radius,
                                      double x0, double y0) {
  if (columns <= 0 || rows <= 0 || radius <= 0)
    throw Error("pillar array of " + std::to_string(columns) + " x " + std::to_string(rows) + " with radius " +
                    std::to_string(radius),
                "give at least one column and one row and a positive radius");
  std::vector<Pillar> pillars;
  pillars.reserve(static_cast<std::size_t>(columns) * rows);
  for (int i = 0; i < columns; ++i)
    for (int j = 0; j < rows; ++j)
      pillars.push_back({x0 + i * pitch_x, y0 + j * pitch_y + (i % 2 == 1 ? 0.5 * pitch_y : 0.0), radius});
  return pillars;
}

Geometry pillar_channel(BoxSize size, std::span<const Pillar> pillars, bool periodic_y, const FlowEnds& ends) {
  Geometry g = empty_box(size, ends);
  if (periodic_y) {
    g.face(Face::YMin) = of_kind(BoundaryKind::Periodic);
    g.face(Face::YMax) = of_kind(BoundaryKind::Periodic);
  }
  const bool periodic_x = ends.x_min.kind == BoundaryKind::Periodic;
  std::vector<std::uint8_t> section(static_cast<std::size_t>(g.nx) * g.ny, 0);
  for (const Pillar& p : pillars) {
    if (!(p.radius > 0))
      throw Error("pillar at (" + std::to_string(p.x) + ", " + std::to_string(p.y) + ") with radius " +
                      std::to_string(p.radius),
                  "give every pillar a positive radius in lattice units");
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        const double dxp = nearest_image(x - p.x, g.nx, periodic_x);
        const double dyp = nearest_image(y - p.y, g.ny, periodic_y);
        if (dxp * dxp + dyp * dyp <= p.radius * p.radius) section[x + static_cast<std::size_t>(g.nx) * y] = 1;
      }
  }
  const std::size_t plane = section.size();
  for (int z = 0; z < g.nz; ++z)
    for (std::size_t i = 0; i < plane; ++i) g.solid[i + plane * z] = section[i];
  return finish(std::move(g));
}

}  // namespace plexus::fluid

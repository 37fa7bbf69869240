// Analytic domains on the lattice (lattice units; sizes from the caller). Cell (i, j, k) has
// its centre at (i, j, k); a Wall face is the halfway plane half a cell outside the last fluid
// layer, so a box of n cells between two Wall faces is exactly n lattice spacings wide.
// Plates and duct walls are the box faces (no solid cells); pillars are solid cells whose centre
// lies inside the circle (a staircase of the cylinder).
#pragma once
#include <span>
#include <vector>

#include "plexus/fluid/geometry.hpp"

namespace plexus::fluid {

enum class Axis : int { X = 0, Y = 1, Z = 2 };

struct BoxSize {
  int nx = 0, ny = 0, nz = 0;
};

// The two ends of the flow direction x.
struct FlowEnds {
  FaceBoundary x_min, x_max;
};
FlowEnds periodic_ends();
// VelocityInlet on XMin with the given peak (lattice units), Outlet on XMax; the generators
// then fill Geometry::inlet_profile (inlet.hpp).
FlowEnds inlet_outlet_ends(double peak_velocity);

// Two plates normal to wall_normal (Y or Z) as Wall faces; the remaining transverse axis is Periodic.
Geometry plate_channel(BoxSize size, Axis wall_normal, const FlowEnds& ends);
// Walls on the four faces normal to y and z.
Geometry rectangular_duct(BoxSize size, const FlowEnds& ends);
// Everything Wall (set a face to MovingWall afterwards for a lid-driven cavity).
Geometry closed_box(BoxSize size);

// A cylinder along z through the whole depth, centre (x, y) and radius in lattice units.
struct Pillar {
  double x = 0, y = 0, radius = 0;
};
// columns x rows pillars at (x0 + i pitch_x, y0 + j pitch_y), odd columns shifted by pitch_y / 2.
std::vector<Pillar> staggered_pillars(int columns, int rows, double pitch_x, double pitch_y, double radius,
                                      double x0, double y0);
// Plates at z as Wall faces; y faces Wall, or Periodic if periodic_y (pillars then wrap across the seam,
// as they do across x when the ends are periodic).
Geometry pillar_channel(BoxSize size, std::span<const Pillar> pillars, bool periodic_y, const FlowEnds& ends);

// Checks every generator runs (geometry.cpp); throw plexus::Error naming the face and the fix.
// Sizes positive, solid sized nx ny nz, both faces of an axis Periodic or neither,
// VelocityInlet only on XMin, Outlet only on XMax.
void check_faces(const Geometry& geometry);
// True if some fluid cell of the x = 0 plane reaches the x = nx - 1 plane through fluid cells
// sharing a face (6-connectivity: a passage open only along a lattice diagonal counts as closed);
// Periodic y and z faces wrap.
bool inlet_reaches_outlet(const Geometry& geometry);

}  // namespace plexus::fluid

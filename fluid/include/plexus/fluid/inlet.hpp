// The Poiseuille-type profile of a VelocityInlet on XMin over the inlet's open cross-section.
//
// Fully developed flow in a straight duct of any cross-section obeys -mu lap2 u = G (the axial
// pressure gradient), u = 0 on the walls. We solve -lap2 u = 1 on the fluid cells of the x = 0
// plane with the 5-point Laplacian; a neighbour that is solid or beyond a Wall/MovingWall face
// is replaced by the wall half a cell away (halfway bounce-back position) through the
// Shortley-Weller difference, e.g. wall on one side at h/2: u'' ~ (4/3) (u_S - 3 u_P). It is exact
// for quadratics (plates: the parabola to solver tolerance) and second order in the cell size for
// curved cross-sections (rectangular duct: the series of validation-data.md section 5).
// Periodic y / z faces wrap. Solved by SOR to a residual of 1e-11 relative to the source.
#pragma once
#include <vector>

#include "plexus/fluid/geometry.hpp"

namespace plexus::fluid {

// How disconnected openings of the inlet plane are scaled against each other.
enum class OpeningScaling {
  CommonPressureGradient,  // one G for all: the profile's global maximum is 1, narrow openings carry less
  EqualPeak,               // each opening normalised to its own maximum of 1
};

struct InletProfile {
  std::vector<double> u;  // ny * nz values, index y + ny z; 0 on solid cells
  int openings = 0;       // connected fluid regions of the plane (4-connectivity, wrapping periodic faces)
};

// Throws plexus::Error if the x = 0 plane has no fluid cell.
InletProfile poiseuille_inlet_profile(const Geometry& geometry,
                                      OpeningScaling scaling = OpeningScaling::CommonPressureGradient);

// Fills geometry.inlet_profile if XMin is a VelocityInlet (and leaves it empty otherwise).
void set_inlet_profile(Geometry& geometry, OpeningScaling scaling = OpeningScaling::CommonPressureGradient);

}  // namespace plexus::fluid

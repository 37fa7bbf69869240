// Reference shapes of cell membranes, all built from a subdivided icosahedron, and rigid placement.
// Lengths in metres. Every mesh returned is closed and counter-clockwise seen from outside.
#pragma once
#include <Eigen/Core>

#include "plexus/membrane/mesh.hpp"

namespace plexus::membrane {

// Icosahedron whose triangles are split into four `subdivisions` times, every node projected onto
// the sphere: 10 * 4^subdivisions + 2 nodes (0 -> 12, 1 -> 42, 2 -> 162, 3 -> 642, 4 -> 2562,
// 5 -> 10242). Nodes of valence 5 (the 12 icosahedron corners) and 6 (all others). Two corners
// sit on the z axis, and from one subdivision on a ring of nodes lies exactly on z = 0.
// subdivisions in 0 .. 8, radius > 0, else plexus::Error.
Mesh icosphere(int subdivisions, double radius);

// Human biconcave red blood cell, Evans & Fung 1972 (Microvasc. Res. 4, 335), axis of symmetry z:
//   z(r) = +-(R0/2) sqrt(1 - rho^2) (C0 + C2 rho^2 + C4 rho^4),  rho = r/R0,
//   C0 = 0.207161, C2 = 2.002558, C4 = -1.122762.
// With R0 = 3.91 um: area 134.1 um^2, volume 94.1 um^3, thickness 0.81 um at the centre and
// 2.57 um at most (rho = 0.70). Built by mapping the unit icosphere point (x, y, z) to
// (R0 x, R0 y, (R0/2) z (C0 + C2 rho^2 + C4 rho^4)) with rho^2 = x^2 + y^2, a smooth map that
// keeps the node count and orientation of icosphere(subdivisions, 1): nodes on the axis give the
// centre thickness R0 C0 exactly, nodes on z = 0 the diameter 2 R0.
Mesh evans_fung_rbc(int subdivisions, double R0 = 3.91e-6);

// Zebrafish red blood cell: nucleated, elliptic and flattened (Watkins et al. 2012), modelled as
// an ellipsoid with full axis lengths long_axis along x, short_axis along y and thickness along z
// (the nucleus is not modelled). No dimensions have been measured for the 32 h embryo: they are a
// scene parameter, and the defaults below are ASSUMED (teleost red cells are about 7 um long and
// upwards), not data.
inline constexpr double assumed_zebrafish_rbc_long_axis = 10e-6;
inline constexpr double assumed_zebrafish_rbc_short_axis = 6e-6;
inline constexpr double assumed_zebrafish_rbc_thickness = 2.5e-6;
Mesh zebrafish_rbc(int subdivisions, double long_axis = assumed_zebrafish_rbc_long_axis,
                   double short_axis = assumed_zebrafish_rbc_short_axis,
                   double thickness = assumed_zebrafish_rbc_thickness);

// Places a mesh: x -> R (s x) + t. `rotation` must be a proper rotation (orthonormal, det +1, so
// that the orientation survives) and scale > 0, else plexus::Error.
void transform(Mesh& mesh, const Eigen::Matrix3d& rotation, const Vec3& translation,
               double scale = 1.0);

}  // namespace plexus::membrane

// Cells against walls and pillars: the signed distance to the wall surface, a short-range
// repulsion that keeps membrane nodes in the fluid, and the count of nodes that are not.
//
// Positions are in lattice units in the frame of ibm.hpp (fluid cell (i, j, k) at (i, j, k)).
// With halfway bounce-back the wall surface lies half a cell from the centre of the last fluid
// cell, so the distance to the wall is taken as (distance between cell centres) - 1/2: exact for
// walls along the lattice planes, a staircase around round pillars. Non-periodic box faces that
// are walls (fixed or moving) count as solid beyond the box; inlet and outlet faces do not.
#pragma once
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "plexus/common/delta_kernel.hpp"
#include "plexus/fluid/geometry.hpp"

namespace plexus::fluid {

// The squared Euclidean distance, in cells, from every cell of an n[0] x n[1] x n[2] grid (index
// i + n[0] (j + n[1] k)) to the nearest cell with feature[cell] set, 1e12 where there is none:
// one exact 1-D transform per axis (Felzenszwalb & Huttenlocher, Theory of Computing 8 (2012)
// 415). A 2-D grid is n[2] = 1 (mask.cpp's round vessels).
std::vector<double> squared_distance_transform(const std::vector<std::uint8_t>& feature, const std::array<int, 3>& n);

// The signed distance to the wall surface at the cell centres (positive in the fluid, negative
// in solids), accurate to within `reach` cells of a wall and clamped to +-reach beyond, on the box
// grown by `pad` cells on every side (wrapped across periodic faces, solid beyond walls,
// continued across the inlet and outlet) so that it can be interpolated anywhere in the box.
class WallDistance {
 public:
  WallDistance() = default;
  WallDistance(const Geometry& geometry, double reach);

  // Trilinear interpolation of the distance at point X, and its gradient (a unit vector away
  // from the wall where one wall is nearest, shorter where two walls compete).
  double at(const double* X, std::array<double, 3>* gradient = nullptr) const;
  bool empty() const { return value_.empty(); }

 private:
  std::array<int, 3> n_{0, 0, 0};  // extent of the grown box
  int pad_ = 0;
  std::vector<float> value_;
};

// Repulsion of a membrane node from the nearest wall (a soft wall, as the soft-sphere
// node-wall interaction of ESPResSo's object-in-fluid model, Cimrak et al. 2014, Comput. Phys.
// Commun. 185, 900): F = S (R / d - 1) along grad d for 0 < d < R, zero beyond R, with d
// clamped below at R / 10 (so |F| <= 9 S; a node already inside a solid is pushed out with 9 S).
// It is the gradient of E = S (R ln(R / d) - R + d), continuous with zero force at d = R.
struct WallRepulsion {
  double range = 0;     // R, lattice units
  double strength = 0;  // S, lattice force units
};

// forces += the repulsion at each point (3 values per point in both arrays). Returns the sum
// of the magnitudes added, for the run log.
double add_wall_forces(const WallDistance& distance, const WallRepulsion& repulsion, std::span<const double> positions,
                       std::span<double> forces);

// Contact of a stiff cell with a wall as a kinematic constraint (docs/validation.md, "Contact of a
// stiff cell"): the lubrication layer between a cell and a wall is thinner than the grid, so the
// lattice cannot stop the cell; this does. Each cell (cell_nodes[c] consecutive points) whose nodes
// lie closer than `gap` to a wall gets the rigid-body velocity V + W x (x - centroid) of least
// kinetic energy, added to all its nodes' velocities, that leaves none of those nodes approaching
// its wall: the cell slides and turns about its contacts but is not pushed (a rigid motion strains
// no membrane). plexus-fluid then stops the fluid inside a held cell with it by direct forcing
// (gram_row_sums). Returns the number of contact nodes of the cells that were held.
std::size_t hold_off_walls(const WallDistance& distance, double gap, std::span<const double> positions,
                           std::span<const std::size_t> cell_nodes, std::span<double> velocities);

// Row sums g_i = sum_j G_ij of the Gram matrix of the kernels of each cell's nodes (membrane/
// mobility.hpp: a force field f smooth over the cell changes the node velocities by about g_i f_i
// within one step, lattice units, rho = 1).
std::vector<double> gram_row_sums(DeltaKernel kernel, std::span<const double> positions,
                                  std::span<const std::size_t> cell_nodes);

// How many points lie in a solid: their nearest cell centre is a solid cell, or lies beyond a
// wall face of the box.
std::size_t points_in_solid(const Geometry& geometry, std::span<const double> positions);

}  // namespace plexus::fluid

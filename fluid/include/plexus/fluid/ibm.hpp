// Immersed boundary coupling on the fluid grid (seed eqs. 13-16; Peskin, Acta Numerica 11, 2002).
// Lagrangian points X_l and forces F_l are flat arrays of 3N doubles in lattice units, in the
// frame where fluid cell (i, j, k) sits at (i, j, k). The 3-D kernel is the product of 1-D
// kernels, D(x - X) = phi(x - X) phi(y - Y) phi(z - Z) (eq. 13, h = 1).
//
// Stencil cells: an axis whose two faces are Periodic wraps; a stencil cell outside the box on a
// non-periodic axis, or solid, is skipped, and the weights of the remaining fluid cells are
// divided by their sum. Spreading then still delivers exactly sum_l F_l to the fluid and
// interpolation stays a weighted average, and both use the same weights, so they remain adjoint.
// A point whose whole stencil is skipped (it lies in a wall) spreads nothing and gets zero velocity;
// both calls return how many such points there were. Only the cells inside the stencils are
// read or written.
#pragma once
#include <cstddef>
#include <span>

#include "plexus/common/delta_kernel.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

// The 1-D kernels phi(r) (seed eq. 14 and others): plexus/common/delta_kernel.hpp, shared with the
// membrane's estimate of the fluid's step response.
using plexus::DeltaKernel;
using plexus::delta_1d;
using plexus::half_width;
using plexus::stencil_width;


// g(x) += sum_l F_l D(x - X_l) into fluid.force_field() (eq. 15); F_l in lattice force units
// (force density times a cell volume of 1). Serial: ForceField::add appends to its touched list,
// so concurrent adds from points with overlapping stencils would race; the stencil weights are
// computed in parallel. On a distributed solver the cells of bricks the rank does not hold are
// skipped (ForceField::add): every rank spreads every point, each keeps its held cells' sums.
// Returns the number of points with no fluid cell in their stencil.
std::size_t spread_forces(DeltaKernel kernel, std::span<const double> positions, std::span<const double> forces,
                          FluidSolver& fluid);

// u_l = sum_x u(x) D(x - X_l) from fluid.velocity(cell) (eq. 16); velocities has 3N entries.
// Each stencil cell's velocity is computed once, not once per point whose stencil holds it.
// Parallel over points. Returns the number of points with no fluid cell in their stencil.
std::size_t interpolate_velocities(DeltaKernel kernel, std::span<const double> positions, const FluidSolver& fluid,
                                   std::span<double> velocities);

}  // namespace plexus::fluid

// Moving membrane nodes: the explicit Euler update of the coupled step (seed eq. 17), the explicit
// stability margin of each membrane term, and quasi-static relaxation under given node loads.
#pragma once
#include <functional>

#include "plexus/membrane/forces.hpp"

namespace plexus::membrane {

// X_{n+1} = X_n + u dt (seed eq. 17); velocities in m/s, dt in s.
void advance_positions(Positions& x, const Positions& velocities, double dt);

// Linearly implicit Euler with a mobility M (a linear map from node forces, N, to node velocities,
// m/s): the node velocity is the fluid's u (its response to the forces spread up to this step) plus
// the response M of the fluid near the nodes to the change of the membrane force over the step,
//   X+ = X + dt [u + M (F(X+) - F(X))],  linearised  (I - dt M J) dX = dt u,  J = dF/dX = -H,
// H the Hessian of the membrane energy, solved by BiCGSTAB (van der Vorst 1992; the matrix is not
// symmetric for a matrix M) with J v from a forward difference of the forces (Jacobian-free, one
// force evaluation per iteration). For a mode of stiffness k, actual response g and estimate m
// (g, m scalars on that mode) the quasi-static amplification per step is
// (1 + dt k (m - g)) / (1 + dt k m): bounded by 1 for every dt k when m >= g / 2. The estimate that
// holds on every mode, smooth ones included, is the step mobility of mobility.hpp. With no mobility
// it is explicit Euler. Equilibria (F = 0, u = 0) are kept exactly.
struct ImplicitStep {
  std::function<void(const Positions& forces, Positions& velocities)> mobility;  // empty: explicit Euler
  double tolerance = 1e-4;  // residual relative to |dt u| (or to the force step when u = 0)
  int max_iterations = 100;
};
struct ImplicitStepResult {
  int iterations = 0;
  double residual = 0;     // relative, at the end
  bool converged = false;  // false: max_iterations reached, or a breakdown of BiCGSTAB
};
// Moves x in place; F is evaluated at x once, then once per iteration.
ImplicitStepResult advance_positions_implicit(const Membrane& membrane, Positions& x, const Positions& velocities,
                                              double dt, const ImplicitStep& options);

// Membrane relaxation time of each term over dt, with l the mean reference edge length and mu
// the viscosity of the surrounding fluid (validation-data.md §8):
//   shear mu l / Gs,  area mu l / K (K of the shear law plus kAl + kAt),  bending mu l^3 / kb.
// A term that is switched off has an infinite margin. These are the Stokes-drag time scales of the
// membrane, not its explicit limit: within one step the fluid answers inertially, and the stability
// map ran explicit Euler stably down to margin 0.009 (docs/validation.md, "Stability map"); the limit
// is the explicit step number of mobility.hpp.
struct StabilityMargins {
  double shear = 0, area = 0, bending = 0;
  double smallest() const;
};
// Throws plexus::Error for viscosity <= 0 or dt <= 0.
StabilityMargins stability_margins(const Membrane& membrane, double viscosity, double dt);

// Quasi-static equilibrium under external node loads (N): find x with F_membrane(x) + loads = 0,
// i.e. minimise E(x) - sum_i loads_i . x_i, by FIRE (Bitzek et al., Phys. Rev. Lett. 97, 170201,
// 2006) on unit nodal masses. Converged when
//   max_i |F_membrane,i + load_i| < tolerance * force_scale,
// force_scale = max_i |load_i|, or Gs * l (l the mean edge length) when all loads are zero.
struct RelaxationOptions {
  double tolerance = 1e-4;
  int max_iterations = 200000;
};
struct RelaxationResult {
  bool converged = false;
  int iterations = 0;
  double residual = 0;  // max |F + load| / force_scale at the end
  MembraneEnergy energy;
};
// Relaxes x in place, starting from its current value. Throws plexus::Error if the shapes of x
// and loads do not match the membrane or the options are out of range.
RelaxationResult relax(const Membrane& membrane, const Positions& loads, Positions& x,
                       const RelaxationOptions& options = {});

}  // namespace plexus::membrane

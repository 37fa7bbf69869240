// Moving membrane nodes: the explicit Euler update of the coupled step (seed eq. 17), the explicit
// stability margin of each membrane term, and quasi-static relaxation under given node loads.
#pragma once
#include "plexus/membrane/forces.hpp"

namespace plexus::membrane {

// X_{n+1} = X_n + u dt (seed eq. 17); velocities in m/s, dt in s.
void advance_positions(Positions& x, const Positions& velocities, double dt);

// Membrane relaxation time of each term over dt, with l the mean reference edge length and mu
// the viscosity of the surrounding fluid (validation-data.md §8):
//   shear mu l / Gs,  area mu l / K (K of the shear law plus kAl + kAt),  bending mu l^3 / kb.
// A term that is switched off has an infinite margin. Below about 1 the explicit update is
// unstable; the coupler should refuse well before that (smallest() < 10 is a warning sign).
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

// Spin-up: a developed, steady flow before the cells are released (DESIGN.md, "Spin-up before
// t = 0"). The lattice Boltzmann fluid is weakly compressible: started from rest, an inlet-driven
// network first has to fill with the pressure that drives its flow, and in long thin vessels that
// charging takes about
//   T = 48 nu L^2 / (pi^2 c_s^2 w^2) steps
// (the slowest mode of a channel of length L and width w with a given inlet flux and an open
// outlet: resistance 12 nu L / w^3 per unit depth, compliance L w / c_s^2), i.e. in proportion to
// the viscosity, while the viscous spreading across a vessel takes w^2 / nu. So the spin-up first
// runs at a small relaxation time (the steady velocity field does not depend on it at low Re),
// then changes to the run's tau (FluidSolver::change_relaxation) and continues until
//   - the flux through every plane x = const agrees with the inlet's within flux_tolerance, and
//   - the velocity field changes by less than change_tolerance (of its largest component) over
//     `change_interval` steps of the run's tau (the coupled run's millisecond).
#pragma once
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <utility>

#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

struct SpinUpOptions {
  double fast_tau = 0.6;            // the charging phase's tau (TRT keeps the walls in place)
  double run_tau = 1;               // the coupled run's tau
  double flux_tolerance = 0.005;    // max_x |Q(x) / Q_inlet - 1|
  double change_tolerance = 1e-3;   // relative change of the field per change_interval steps
  std::int64_t change_interval = 1000;
  std::int64_t max_steps = 2000000;  // both phases together
};

struct SpinUpResult {
  bool converged = false;
  std::int64_t fast_steps = 0, run_steps = 0;
  double flux_uniformity = 0;  // max_x |Q(x) / Q_inlet - 1| at the end
  int worst_plane = 0;         // the x of that maximum
  double change = 0;           // relative change over the last change_interval
  std::string summary() const;  // one line for the run log
};

// The flux uniformity of the current field: max over planes x of |Q(x) / Q(0) - 1|, and its x.
std::pair<double, int> flux_uniformity(const FluidSolver& fluid);
// The same from the flow rates Q(x) of every plane (on several ranks, the sums of the ranks' own).
std::pair<double, int> flux_uniformity(std::span<const double> rates);

// The charging time T above, in steps at this tau, for the geometry's length L = nx and mean vessel
// width w = 4 <d> (<d> the mean distance of the fluid cells to the nearest wall: w / 4 between plates).
double charging_steps(const Geometry& geometry, double tau);

// The charging phase's tau: critical damping of the slowest pressure mode of the network,
// nu = pi c_s w^2 / (12 L) (spin_up.cpp), but not below 0.7 (measured on the synthetic plexus:
// 12 500 steps per e-fold at tau 0.7 against about 96 000 at tau 2; below, a slow layer at a
// bounce-back inlet takes over), and not above run_tau.
double fast_spin_up_tau(const Geometry& geometry, double run_tau);

// Runs `fluid` (built at options.fast_tau) to the developed flow at options.run_tau. `progress`,
// if given, is called after every check with the steps so far and the current uniformity.
SpinUpResult spin_up(FluidSolver& fluid, const SpinUpOptions& options,
                     const std::function<void(std::int64_t, double)>& progress = {});

}  // namespace plexus::fluid

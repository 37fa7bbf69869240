// The fluid's response, within one coupled step, to the membrane's node forces: the mobility of the
// implicit membrane update (dynamics.hpp, advance_positions_implicit).
//
// A force F_j spread with the kernel D (seed eq. 15) adds the momentum F_j dt D(x - X_j) / dx^3 per
// unit volume to the lattice in one step (Guo forcing); interpolated back at X_i (eq. 16) it changes
// the node velocities by
//   dU_i = c sum_j G_ij F_j,   G_ij = sum_x D(x - X_i) D(x - X_j),   c = beta dt / (rho dx^3),
// before viscosity spreads it further. G is the Gram matrix of the nodes' kernels: symmetric, positive
// semi-definite, and it couples every pair of nodes closer than the kernel's support. Its largest
// eigenvalues belong to smooth modes (a patch of nodes moving together: sum_j G_ij is about the
// number of nodes within a kernel's reach), its smallest to node-scale wiggles the kernel filters
// out. A scalar self-mobility (G_ii only, or 1/(6 pi mu a_h)) underestimates the smooth modes by
// the nodes-per-kernel ratio, which is why it does not stabilise a stiff membrane (validation.md).
//
// The membrane does not know the fluid grid's origin: the stencils are taken on a grid with a node
// at the origin of space. G depends on the offset by at most a few per cent (the 4-point kernels'
// sums of squares are 3/8 for any offset).
#pragma once
#include <cstdint>
#include <vector>

#include "plexus/common/delta_kernel.hpp"
#include "plexus/membrane/forces.hpp"

namespace plexus::membrane {

class StepMobility {
 public:
  // coefficient c = beta dt / (rho dx^3), m/(N s); dx in m.
  StepMobility(DeltaKernel kernel, double dx, double coefficient);
  // The stencils of the nodes at x (call once per step, at X_n).
  void set_positions(const Positions& x);
  // u = c G f for the positions last set.
  void apply(const Positions& f, Positions& u) const;

 private:
  DeltaKernel kernel_;
  double dx_, coefficient_;
  int width_;
  std::size_t cells_ = 0;            // of the local grid covering every stencil
  std::vector<std::int32_t> cell_;   // width^3 local cells per node
  std::vector<double> weight_;       // their weights D(x - X_i)
  mutable std::vector<double> grid_;  // 3 components per local cell
};

// The explicit update's step number in the inertial regime of the coupled step (docs/validation.md,
// "Stability map"): within one step the fluid answers node forces by u = c G F (above), so explicit
// Euler multiplies a small displacement v about x by (I - dt c G H), H = -dF/dX the membrane's
// stiffness. G H is similar to the symmetric G^1/2 H G^1/2, so its eigenvalues are real, and where H is
// positive semi-definite (a stress-free x) they lie in [0, lambda_max]. Returns dt c lambda_max (the
// mobility holds c), by power iteration with H v from a central difference of the forces; explicit
// Euler of that mode alone is stable below 2. Throws plexus::Error if x does not match the membrane.
double explicit_step_number(const Membrane& membrane, const Positions& x, StepMobility& mobility, double dt);

}  // namespace plexus::membrane

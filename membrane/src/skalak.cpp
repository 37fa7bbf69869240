// Shear energy by linear-triangle FEM (seed eqs. 8-10; Charrier et al. 1989, Krüger 2012).
//
// Per triangle, with e1 = x1 - x0, e2 = x2 - x0 and a = e1.e1, b = e1.e2, c = e2.e2:
//   I1 = g11 a + 2 g12 b + g22 c - 2,   I2 = (a c - b^2) / det M0 - 1,
//   E  = A0 W(I1, I2),
//   dE/de1 = 2 E_a e1 + E_b e2,  dE/de2 = E_b e1 + 2 E_c e2  (E_a = dE/da, ...),
// and the forces are F1 = -dE/de1, F2 = -dE/de2, F0 = -(F1 + F2). They are combinations of the
// edge vectors, so their sum and their torque vanish exactly. The kernel is
// detail::triangle_terms (element_forces.hpp), shared with the area and volume terms.
#include <cassert>

#include "element_forces.hpp"

namespace plexus::membrane {

double shear_energy(const Membrane& membrane, const Positions& x) {
  assert(x.cols() == membrane.reference.vertex_count);
  return detail::triangle_terms<true, false, false, false>(membrane, x.data(), nullptr, {}).shear;
}

double add_shear_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  assert(x.cols() == membrane.reference.vertex_count && forces.cols() == x.cols());
  return detail::triangle_terms<true, false, false, true>(membrane, x.data(), forces.data(), {}).shear;
}

}  // namespace plexus::membrane

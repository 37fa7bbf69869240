// Body-force density on the fluid cells (lattice units), sparse in time: the immersed
// boundary adds to the cells inside its stencils and clear() zeroes only those cells,
// so no step pays for a full-grid clear. The solver applies Guo forcing only where
// is_touched is set (plus any uniform body force of the scene).
#pragma once
#include <cstdint>
#include <vector>

namespace plexus::fluid {

struct ForceField {
  std::vector<double> g;                 // 3 per cell id (FluidSolver::fluid_index): gx, gy, gz
  std::vector<std::int32_t> touched;     // cells holding a non-zero g
  std::vector<std::uint8_t> is_touched;  // 1 per cell id

  // cells: the number of cell ids, the solver's storage slots (more than its fluid cells).
  void resize(std::size_t cells) {
    g.assign(3 * cells, 0.0);
    is_touched.assign(cells, 0);
    touched.clear();
  }
  void add(std::int32_t cell, double gx, double gy, double gz) {
    if (!is_touched[cell]) {
      is_touched[cell] = 1;
      touched.push_back(cell);
    }
    double* c = &g[3 * static_cast<std::size_t>(cell)];
    c[0] += gx;
    c[1] += gy;
    c[2] += gz;
  }
  void clear() {
    for (std::int32_t cell : touched) {
      double* c = &g[3 * static_cast<std::size_t>(cell)];
      c[0] = c[1] = c[2] = 0.0;
      is_touched[cell] = 0;
    }
    touched.clear();
  }
};

}  // namespace plexus::fluid

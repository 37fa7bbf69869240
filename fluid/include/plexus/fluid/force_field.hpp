// Body-force density on the fluid cells (lattice units), sparse in time: the immersed
// boundary adds to the cells inside its stencils and clear() zeroes only those cells,
// so no step pays for a full-grid clear. The solver applies Guo forcing only where
// is_touched is set (plus any uniform body force of the scene).
//
// Where a cell's values sit: on one process at its cell id (resize()). On a distributed solver
// (FluidSolver::distribute, docs/fluid.md "Running the fluid on several ranks") the field spans
// the rank's held bricks only, numbered as its held populations are (hold()): every rank spreads
// every point, and add() skips the cells of bricks it does not hold, whose owner adds them in the
// single-process order.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

namespace plexus::fluid {

struct ForceField {
  static constexpr int lanes = 8;        // cells a storage brick (kernels::lanes; lbm_solver.cpp asserts it)
  std::vector<double> g;                 // 3 per index(cell): gx, gy, gz
  std::vector<std::int32_t> touched;     // cell ids (FluidSolver::fluid_index) holding a non-zero g here
  std::vector<std::uint8_t> is_touched;  // 1 per index(cell)

  // cells: the number of cell ids, the solver's storage slots (more than its fluid cells).
  void resize(std::size_t cells) {
    mapped_ = false;
    held_brick_ = {};
    assign(cells);
  }
  // Only the bricks b with held_brick[b] >= 0, the held_bricks ones: cell id c at index
  // lanes * held_brick[c / lanes] + c % lanes. held_brick is the solver's table and outlives the field.
  void hold(std::span<const std::int32_t> held_brick, std::size_t held_bricks) {
    mapped_ = true;
    held_brick_ = held_brick;
    assign(lanes * held_bricks);
  }
  // The index of a cell's values, -1 for a cell of a brick not held here.
  std::int64_t index(std::int32_t cell) const {
    if (!mapped_) return cell;
    const std::size_t brick = static_cast<std::size_t>(cell) / lanes;
    if (brick >= held_brick_.size() || held_brick_[brick] < 0) return -1;
    return std::int64_t{lanes} * held_brick_[brick] + cell % lanes;
  }

  void add(std::int32_t cell, double gx, double gy, double gz) {
    const std::int64_t i = index(cell);
    if (i < 0) return;
    if (!is_touched[i]) {
      is_touched[i] = 1;
      touched.push_back(cell);
    }
    double* c = &g[3 * static_cast<std::size_t>(i)];
    c[0] += gx;
    c[1] += gy;
    c[2] += gz;
  }
  void clear() {
    for (std::int32_t cell : touched) {
      const std::size_t i = static_cast<std::size_t>(index(cell));
      double* c = &g[3 * i];
      c[0] = c[1] = c[2] = 0.0;
      is_touched[i] = 0;
    }
    touched.clear();
  }
  // The bytes of g and is_touched (the touched list besides: 4 a touched cell).
  std::size_t bytes() const { return sizeof(double) * g.size() + is_touched.size(); }

 private:
  void assign(std::size_t indices) {
    // The old arrays go first (the new ones never come on top of them).
    std::vector<double>().swap(g);
    std::vector<std::uint8_t>().swap(is_touched);
    g.assign(3 * indices, 0.0);
    is_touched.assign(indices, 0);
    touched.clear();
  }
  bool mapped_ = false;
  std::span<const std::int32_t> held_brick_;
};

}  // namespace plexus::fluid

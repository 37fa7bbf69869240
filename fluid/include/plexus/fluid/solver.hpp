// The lattice Boltzmann solver (owned by the LBM work; extend, but keep these members:
// the immersed boundary, the fluid process and the output code are written against them).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "plexus/fluid/force_field.hpp"
#include "plexus/fluid/geometry.hpp"

namespace plexus::fluid {

enum class LatticeKind { D3Q19, D3Q27 };
enum class Collision { BGK, TRT };

struct FluidParams {
  LatticeKind lattice = LatticeKind::D3Q27;
  Collision collision = Collision::BGK;
  double tau = 1.0;                               // relaxation time; nu = (tau - 1/2) / 3
  double magic = 3.0 / 16.0;                      // TRT magic parameter Lambda
  std::array<double, 3> body_force{0, 0, 0};      // uniform force density, lattice units
  double rho0 = 1.0;                              // initial density
  double mach_limit = 0.1;                        // |u| / c_s allowed
};

class FluidSolver {
 public:
  virtual ~FluidSolver() = default;
  // One collide + stream + boundaries step, with Guo forcing from force_field() and the
  // uniform body force. Does not clear the force field (the caller does, after interpolation).
  virtual void step() = 0;
  virtual std::int64_t steps_done() const = 0;

  virtual const Geometry& geometry() const = 0;
  virtual const FluidParams& params() const = 0;
  virtual std::size_t fluid_cells() const = 0;
  // Dense map of the whole box (index x + nx (y + ny z)) to a fluid cell, -1 for solid.
  virtual const std::int32_t* fluid_index() const = 0;
  virtual std::array<int, 3> coordinates(std::int32_t cell) const = 0;

  virtual ForceField& force_field() = 0;
  // Macroscopic moments of the current populations (eqs. 5-6 of the seed, Guo's half-force shift).
  virtual std::array<double, 3> velocity(std::int32_t cell) const = 0;
  virtual double density(std::int32_t cell) const = 0;
};

std::unique_ptr<FluidSolver> make_solver(const Geometry& geometry, const FluidParams& params);

}  // namespace plexus::fluid

#include "plexus/membrane/mobility.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "plexus/common/error.hpp"

namespace plexus::membrane {

StepMobility::StepMobility(DeltaKernel kernel, double dx, double coefficient)
    : kernel_(kernel), dx_(dx), coefficient_(coefficient), width_(stencil_width(kernel)) {
  if (!(dx > 0) || !(coefficient > 0))
    throw Error("step mobility: dx = " + std::to_string(dx) + " m, coefficient = " + std::to_string(coefficient),
                "give the lattice spacing and beta dt / (rho dx^3), both > 0");
}

void StepMobility::set_positions(const Positions& x) {
  const auto n = static_cast<std::size_t>(x.cols());
  const int w = width_;
  const double s = half_width(kernel_);
  std::vector<std::array<int, 3>> first(n);
  std::vector<std::array<std::array<double, 4>, 3>> weight(n);
  std::array<int, 3> lo{}, hi{};
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const double X = x(a, static_cast<Eigen::Index>(i)) / dx_;
      const int f = static_cast<int>(std::floor(X - s)) + 1;
      first[i][a] = f;
      for (int k = 0; k < w; ++k) weight[i][a][k] = delta_1d(kernel_, f + k - X);
      lo[a] = i == 0 ? f : std::min(lo[a], f);
      hi[a] = i == 0 ? f + w : std::max(hi[a], f + w);
    }
  std::array<std::size_t, 3> size{};
  for (int a = 0; a < 3; ++a) size[a] = n ? static_cast<std::size_t>(hi[a] - lo[a]) : 0;
  if (static_cast<double>(size[0]) * size[1] * size[2] > 1e8)
    throw Error("step mobility: the nodes of one cell spread over " + std::to_string(size[0]) + " x " +
                    std::to_string(size[1]) + " x " + std::to_string(size[2]) + " lattice cells",
                "the cell has blown up: lower the time step (fluid.tau) or soften the membrane");
  cells_ = size[0] * size[1] * size[2];
  const std::size_t stencil = static_cast<std::size_t>(w) * w * w;
  cell_.resize(n * stencil);
  weight_.resize(n * stencil);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t e = i * stencil;
    for (int c = 0; c < w; ++c)
      for (int b = 0; b < w; ++b)
        for (int a = 0; a < w; ++a, ++e) {
          cell_[e] = static_cast<std::int32_t>(
              static_cast<std::size_t>(first[i][0] - lo[0] + a) +
              size[0] * (static_cast<std::size_t>(first[i][1] - lo[1] + b) +
                         size[1] * static_cast<std::size_t>(first[i][2] - lo[2] + c)));
          weight_[e] = weight[i][0][a] * weight[i][1][b] * weight[i][2][c];
        }
  }
  grid_.assign(3 * cells_, 0.0);
}

void StepMobility::apply(const Positions& f, Positions& u) const {
  const std::size_t stencil = static_cast<std::size_t>(width_) * width_ * width_;
  const auto n = static_cast<Eigen::Index>(stencil ? cell_.size() / stencil : 0);
  if (f.cols() != n)
    throw Error("step mobility: " + std::to_string(f.cols()) + " forces for " + std::to_string(n) + " nodes",
                "set_positions with the same nodes first");
  std::fill(grid_.begin(), grid_.end(), 0.0);
  double* g = grid_.data();
  for (Eigen::Index i = 0; i < n; ++i) {  // spread (eq. 15)
    const std::int32_t* cell = &cell_[static_cast<std::size_t>(i) * stencil];
    const double* wt = &weight_[static_cast<std::size_t>(i) * stencil];
    const double fx = f(0, i), fy = f(1, i), fz = f(2, i);
    for (std::size_t e = 0; e < stencil; ++e) {
      double* ge = g + 3 * static_cast<std::size_t>(cell[e]);
      ge[0] += wt[e] * fx;
      ge[1] += wt[e] * fy;
      ge[2] += wt[e] * fz;
    }
  }
  u.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {  // interpolate (eq. 16)
    const std::int32_t* cell = &cell_[static_cast<std::size_t>(i) * stencil];
    const double* wt = &weight_[static_cast<std::size_t>(i) * stencil];
    double vx = 0, vy = 0, vz = 0;
    for (std::size_t e = 0; e < stencil; ++e) {
      const double* ge = g + 3 * static_cast<std::size_t>(cell[e]);
      vx += wt[e] * ge[0];
      vy += wt[e] * ge[1];
      vz += wt[e] * ge[2];
    }
    u(0, i) = coefficient_ * vx;
    u(1, i) = coefficient_ * vy;
    u(2, i) = coefficient_ * vz;
  }
}

double explicit_step_number(const Membrane& membrane, const Positions& x, StepMobility& mobility, double dt) {
  const Eigen::Index n = membrane.reference.vertex_count;
  if (x.cols() != n)
    throw Error("explicit step number: " + std::to_string(x.cols()) + " positions for a membrane of " +
                    std::to_string(n) + " nodes",
                "give the membrane's own node positions");
  mobility.set_positions(x);
  // A fixed, smooth-and-rough start (every mode present); 200 iterations: the error of the power
  // iteration's estimate falls as (lambda_2 / lambda_max)^k, and 1 % is enough for a verdict.
  Positions v(3, n), plus(3, n), minus(3, n), hv(3, n), w(3, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) v(a, i) = std::sin(1.0 + 7.3 * static_cast<double>(i) + 2.1 * a);
  const double h = 1e-6 * membrane.reference.mean_edge_length;
  double lambda = 0;
  for (int k = 0; k < 200; ++k) {
    v /= v.norm();
    membrane_forces(membrane, x + h * v, plus);
    membrane_forces(membrane, x - h * v, minus);
    hv = (minus - plus) / (2 * h);
    mobility.apply(hv, w);
    lambda = w.norm();
    v = w;
    if (!(lambda > 0)) return 0;
  }
  return dt * lambda;
}

}  // namespace plexus::membrane

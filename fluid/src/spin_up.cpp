// Spin-up to a developed flow (spin_up.hpp).
#include "plexus/fluid/spin_up.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <tuple>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/fluid/contact.hpp"

namespace plexus::fluid {

std::pair<double, int> flux_uniformity(const FluidSolver& fluid) {
  std::vector<double> rates(static_cast<std::size_t>(fluid.geometry().nx));
  for (std::size_t x = 0; x < rates.size(); ++x) rates[x] = fluid.flow_rate(static_cast<int>(x));
  return flux_uniformity(rates);
}

std::pair<double, int> flux_uniformity(std::span<const double> rates) {
  const double inlet = rates.empty() ? 0 : rates[0];
  if (!(std::abs(inlet) > 0)) return {std::numeric_limits<double>::infinity(), 0};
  double worst = 0;
  int at = 0;
  for (std::size_t x = 1; x < rates.size(); ++x) {
    const double d = std::abs(rates[x] / inlet - 1);
    if (!(d <= worst)) {
      worst = d;
      at = static_cast<int>(x);
    }
  }
  return {worst, at};
}

namespace {

// w = 4 <d>, <d> the mean distance of the fluid cells to the nearest wall (up to 16 cells: the
// distance field of a wider reach would cost a box grown by that much on every side).
double mean_width(const Geometry& g) {
  const WallDistance distance(g, 16.0);  // vessels wider than 32 cells count as 32 wide
  double sum = 0;
  std::size_t n = 0;
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x)
        if (!g.is_solid(x, y, z)) {
          const double X[3] = {double(x), double(y), double(z)};
          sum += distance.at(X);
          ++n;
        }
  return n ? 4 * sum / n : 1;
}

constexpr double cs2 = 1.0 / 3;

}  // namespace

double charging_steps(const Geometry& g, double tau) {
  const double w = mean_width(g), nu = (tau - 0.5) / 3;
  return 48 * nu * double(g.nx) * g.nx / (M_PI * M_PI * cs2 * w * w);
}

double fast_spin_up_tau(const Geometry& g, double run_tau) {
  // The pressure obeys a damped wave equation along the vessels (a telegraph equation): waves
  // at c_s over the length L, damped by the wall friction 12 nu / w^2 of a slit. Overdamped it
  // charges diffusively in 48 nu L^2 / (pi^2 c_s^2 w^2), which grows with nu; underdamped it
  // rings for w^2 / (12 nu), which grows as nu falls. Critical damping of the slowest mode
  // (wavelength 4 L), 12 nu / w^2 = pi c_s / L, is the fastest: nu = pi c_s w^2 / (12 L).
  const double w = mean_width(g);
  const double nu = M_PI * std::sqrt(cs2) * w * w / (12.0 * g.nx);
  return std::min(run_tau, std::max(3 * nu + 0.5, 0.7));
}

std::string SpinUpResult::summary() const {
  char line[256];
  std::snprintf(line, sizeof line,
                "spin-up %s: %lld steps at the fast tau, %lld at the run's; flux through every plane within "
                "%.3f %% of the inlet's (worst at x = %d), field change %.2e per interval",
                converged ? "converged" : "NOT converged", static_cast<long long>(fast_steps),
                static_cast<long long>(run_steps), 100 * flux_uniformity, worst_plane, change);
  return line;
}

namespace {

double relative_change(const std::vector<double>& a, const std::vector<double>& b) {
  double largest = 0, scale = 1e-300;
  for (std::size_t k = 0; k < a.size(); ++k) {
    largest = std::max(largest, std::abs(a[k] - b[k]));
    scale = std::max(scale, std::abs(b[k]));
  }
  return largest / scale;
}

}  // namespace

SpinUpResult spin_up(FluidSolver& fluid, const SpinUpOptions& o, const std::function<void(std::int64_t, double)>& progress) {
  SpinUpResult r;
  // Phase 1: charge at the fast tau until the flux is uniform to the tolerance, or until the
  // charging is done and what is left falls slowly: the layer next to a bounce-back inlet relaxes
  // more slowly the smaller tau is (measured), and faster at the run's tau (phase 2).
  if (o.fast_tau != fluid.params().tau)
    throw Error("spin-up: the solver runs at tau " + std::to_string(fluid.params().tau) + ", the options say " +
                    std::to_string(o.fast_tau),
                "build the solver at SpinUpOptions::fast_tau");
  const auto check_every = std::max<std::int64_t>(50, std::llround(0.05 * charging_steps(fluid.geometry(), o.fast_tau)));
  // Stalled: below twice the tolerance and less than 5 % lower than ten checks (half a charging
  // time) ago; single checks wiggle with the pressure waves of a weakly damped network.
  std::vector<double> history;
  for (bool charging = o.fast_tau != o.run_tau; charging;) {
    for (std::int64_t k = 0; k < check_every; ++k) fluid.step();
    r.fast_steps += check_every;
    if (auto bad = fluid.check_stability()) throw Error("spin-up: " + bad->message(), bad->fix);
    std::tie(r.flux_uniformity, r.worst_plane) = flux_uniformity(fluid);
    if (progress) progress(r.fast_steps, r.flux_uniformity);
    history.push_back(r.flux_uniformity);
    const bool stalled = history.size() > 10 && r.flux_uniformity < 2 * o.flux_tolerance &&
                         r.flux_uniformity > 0.95 * history[history.size() - 11];
    charging = !(r.flux_uniformity < o.flux_tolerance || stalled);
    if (r.fast_steps >= o.max_steps) return r;
  }
  // Phase 2: the run's tau, one change interval at a time.
  if (o.run_tau != fluid.params().tau) fluid.change_relaxation(o.run_tau);
  std::vector<double> last = fluid.velocity_field();
  for (;;) {
    for (std::int64_t k = 0; k < o.change_interval; ++k) fluid.step();
    r.run_steps += o.change_interval;
    if (auto bad = fluid.check_stability()) throw Error("spin-up: " + bad->message(), bad->fix);
    std::vector<double> now = fluid.velocity_field();
    r.change = relative_change(now, last);
    last.swap(now);
    std::tie(r.flux_uniformity, r.worst_plane) = flux_uniformity(fluid);
    if (progress) progress(r.fast_steps + r.run_steps, r.flux_uniformity);
    if (r.flux_uniformity < o.flux_tolerance && r.change < o.change_tolerance) {
      r.converged = true;
      return r;
    }
    if (r.fast_steps + r.run_steps >= o.max_steps) return r;
  }
}

}  // namespace plexus::fluid

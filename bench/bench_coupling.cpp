// plexus-bench-coupling: what the coupling costs per step next to what the solvers compute.
//
// Coupling: the coupler's real step loop (coupler/src/step_loop.cpp) over the real ZeroMQ
// transport (ipc:// and tcp://127.0.0.1), against a mock fluid and a mock membrane that compute
// nothing but send the real messages: POSITIONS_FORCES and VELOCITIES of cells x 2562 nodes.
// Compute: one step of the real solvers on the same nodes: membrane forces (Skalak + Dupin
// penalties + bending, human RBC moduli) of every cell, then the fluid's spread (seed eq. 15),
// collide and stream, and interpolation (eq. 16) on a periodic plate channel of ~1e5 and ~1e6 cells.
// The participants run one after the other within a step (docs/protocol.md 4.2), so the
// overhead fraction is coupling / (membrane + fluid). Medians of repetitions.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

#include <unistd.h>

#include "plexus/coupler/step_loop.hpp"
#include "plexus/fluid/ibm.hpp"
#include "plexus/fluid/shapes.hpp"
#include "plexus/fluid/solver.hpp"
#include "plexus/membrane/forces.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/moduli.hpp"
#include "plexus/membrane/topology.hpp"
#include "plexus/participant/participant.hpp"
#include "plexus/transport/zmq_endpoint.hpp"

using namespace plexus;
using clock_type = std::chrono::steady_clock;
using protocol::MessageType;

namespace {

constexpr int nodes_per_cell = 2562;  // icosphere of 4 subdivisions

double seconds_since(clock_type::time_point t) { return std::chrono::duration<double>(clock_type::now() - t).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The mocks announce streamed steps as plexus-fluid and plexus-membrane do (docs/protocol.md 4.2.1).
participant::Options streamed() {
  participant::Options o;
  o.capabilities.emplace_back(protocol::streamed_steps);
  return o;
}

// Mock fluid: one VELOCITIES (all zero) per POSITIONS_FORCES once the one marked then_step is in.
void mock_fluid(const std::string& endpoint) {
  participant::Participant link(endpoint, "fluid", streamed());
  link.accept({0, 1e-7, "mock fluid"});
  std::map<std::string, std::vector<double>> velocities;
  for (;;) {
    const protocol::Message m = link.next();
    if (m.type() == MessageType::positions_forces) {
      const auto d = protocol::read_node_data(m);
      link.wait_released();  // the velocities sent last step are borrowed until released
      velocities[d.origin].assign(d.positions.size(), 0.0);
      if (!d.then_step) continue;
      for (const auto& [origin, u] : velocities)
        link.send(protocol::make_velocities(m.header.step, m.header.time, m.header.dt, u, origin));
    } else if (m.type() == MessageType::bye) {
      return link.finish();
    }
  }
}

// Mock membrane: constant positions and forces of `nodes` nodes, sent on STEP (the first step)
// and in answer to each VELOCITIES.
void mock_membrane(const std::string& endpoint, std::size_t nodes) {
  participant::Participant link(endpoint, "membrane/0", streamed());
  const std::vector<double> positions(3 * nodes, 1e-6), forces(3 * nodes, 1e-12);
  link.accept({static_cast<std::int64_t>(nodes), 0, "mock membrane"});
  for (;;) {
    const protocol::Message m = link.next();
    if (m.type() == MessageType::step) {
      link.send(protocol::make_positions_forces(m.header.step, m.header.time, m.header.dt, positions, forces));
    } else if (m.type() == MessageType::velocities) {  // moved to X_{n+1}: X_{n+1}, F(X_{n+1})
      link.send(protocol::make_positions_forces(m.header.step + 1, m.header.time + m.header.dt, m.header.dt,
                                                positions, forces));
    } else if (m.type() == MessageType::bye) {
      return link.finish();
    }
  }
}

// Wall time per step of the coupler's loop with the two mocks (handshake excluded).
double coupling_seconds_per_step(const std::string& bind, int cells, int steps) {
  zmq::context_t context;
  transport::ZmqRouter router(context, bind);
  coupler::LoopSettings settings;
  settings.session = router.session();
  settings.participants = {{"fluid", "", {}}, {"membrane/0", "", {}}};
  settings.steps = steps;
  settings.progress_interval = std::chrono::hours(1);
  settings.run_directory = std::filesystem::temp_directory_path();
  std::thread fluid(mock_fluid, router.endpoint());
  std::thread membrane(mock_membrane, router.endpoint(), static_cast<std::size_t>(cells) * nodes_per_cell);
  coupler::StepLoop loop(router, settings);
  // The loop's log lines (joins, closing progress) are not part of the table.
  std::ostringstream silenced;
  auto* out = std::cout.rdbuf(silenced.rdbuf());
  loop.handshake();
  const auto t0 = clock_type::now();
  loop.run();
  const double s = seconds_since(t0);
  std::cout.rdbuf(out);
  fluid.join();
  membrane.join();
  return s / steps;
}

struct Compute {
  double membrane, fluid;
};

// Membrane forces of every cell, then spread, step and interpolate on an n^3 channel.
Compute compute_seconds_per_step(int n, int cells, int repetitions) {
  const double radius = 3.9e-6, dx = 0.5e-6;  // a human RBC at dx = 0.5 um: 7.8 lattice units
  const membrane::Mesh mesh = membrane::icosphere(4, radius);
  const membrane::Membrane cell = membrane::make_membrane(mesh, membrane::build_topology(mesh), membrane::human_rbc_moduli());
  membrane::Positions forces(3, mesh.vertices.cols());

  const fluid::Geometry geometry = fluid::plate_channel({n, n, n}, fluid::Axis::Z, fluid::periodic_ends());
  fluid::FluidParams params;
  params.lattice = fluid::LatticeKind::D3Q19;
  params.collision = fluid::Collision::TRT;
  const auto solver = fluid::make_solver(geometry, params);
  // Cells on a row along x through the channel's middle, in lattice units, small lattice forces.
  std::vector<double> positions, lattice_forces(3 * static_cast<std::size_t>(cells) * nodes_per_cell, 1e-6);
  for (int c = 0; c < cells; ++c)
    for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i) {
      const double cx = (c + 0.5) * n / cells;
      positions.push_back(std::fmod(cx + mesh.vertices(0, i) / dx, n));
      positions.push_back(n / 2.0 + mesh.vertices(1, i) / dx);
      positions.push_back(n / 2.0 + mesh.vertices(2, i) / dx);
    }
  std::vector<double> velocities(positions.size());

  std::vector<double> membrane_s, fluid_s;
  for (int r = 0; r <= repetitions; ++r) {  // r = 0 warms caches and pages up
    auto t0 = clock_type::now();
    for (int c = 0; c < cells; ++c) {
      forces.setZero();
      membrane::membrane_forces(cell, mesh.vertices, forces);
    }
    const double m = seconds_since(t0);
    t0 = clock_type::now();
    fluid::spread_forces(fluid::DeltaKernel::Cosine4, positions, lattice_forces, *solver);
    solver->step();
    fluid::interpolate_velocities(fluid::DeltaKernel::Cosine4, positions, *solver, velocities);
    solver->force_field().clear();
    const double f = seconds_since(t0);
    if (r > 0) {
      membrane_s.push_back(m);
      fluid_s.push_back(f);
    }
  }
  return {median(membrane_s), median(fluid_s)};
}

}  // namespace

int main() {
  transport::keep_message_buffers_mapped();  // as plexus-coupler and the participants do
  const std::string ipc = "ipc:///tmp/plexus-bench-coupling-" + std::to_string(::getpid()) + ".sock";
  const struct {
    const char* name;
    std::string bind;
  } transports[] = {{"ipc", ipc}, {"tcp", "tcp://127.0.0.1:*"}};
  const int cell_counts[] = {1, 10};
  const int fluid_sizes[] = {46, 100};  // 97336 and 1e6 lattice cells

  // coupling[transport][cells]: median over 5 runs of 40 steps each.
  std::map<std::pair<std::string, int>, double> coupling;
  for (const auto& t : transports)
    for (int cells : cell_counts) {
      std::vector<double> runs;
      for (int r = 0; r < 5; ++r) runs.push_back(coupling_seconds_per_step(t.bind, cells, 40));
      coupling[{t.name, cells}] = median(runs);
    }

  std::printf("coupling overhead per step (median): coupler loop with mock participants over ZeroMQ,\n"
              "compute = membrane forces (2562 nodes per cell) + fluid spread/step/interpolate (D3Q19 TRT),\n"
              "OpenMP threads: %d\n\n", omp_get_max_threads());
  std::printf("%10s %6s %6s %12s %12s %12s %10s\n", "fluid", "cells", "link", "coupling ms", "membrane ms",
              "fluid ms", "overhead");
  for (int n : fluid_sizes)
    for (int cells : cell_counts) {
      const Compute c = compute_seconds_per_step(n, cells, 15);
      for (const auto& t : transports) {
        const double k = coupling[{t.name, cells}];
        std::printf("%10d %6d %6s %12.3f %12.3f %12.3f %9.2f %%\n", n * n * n, cells, t.name, 1e3 * k,
                    1e3 * c.membrane, 1e3 * c.fluid, 100 * k / (c.membrane + c.fluid));
      }
    }
  std::printf("\ntarget: overhead <= 3 %% for the 1e6-cell fluid\n");
  return 0;
}

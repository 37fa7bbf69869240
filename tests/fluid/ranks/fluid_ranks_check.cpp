// The fluid on N MPI ranks against one process, bit for bit (tests/fluid/mpi.cmake).
//   fluid-ranks-check GEOMETRY --steps N --out FILE [--serial] [--capsule]
// GEOMETRY: `dense` (a periodic box with a body force, D3Q27 BGK), `dense19` (the same, D3Q19
// TRT), or a scene file (its fluid: lattice, collision, tau, boundaries; `--dx` overrides the
// scene's). Every cell starts from the equilibrium of a smooth density and velocity wave. --capsule adds a sphere of immersed-boundary points near the box centre, spread and
// interpolated every step and moved by the interpolated velocity (the coupled step of DESIGN.md
// without the membrane: the force is a spring pulling each point towards an ellipsoid, so the
// points cross the cuts between ranks). --round-robin deals the bricks out one by one, so that
// every kind of link (periodic, walls, inlet, outlet) crosses ranks. --serial runs the plain solver (no decomposition);
// without it the solver is distributed over the ranks of MPI_COMM_WORLD. Rank 0 writes FILE:
// the state (the populations the next step reads) of every fluid cell in storage order, the
// velocity and density fields, and with --capsule the interpolated velocities of every step;
// two runs agree if and only if the files are byte for byte equal.
#include <mpi.h>

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>

#include "plexus/common/config.hpp"
#include "plexus/common/error.hpp"
#include "plexus/fluid/ibm.hpp"
#include "plexus/fluid/ranks.hpp"
#include "plexus/fluid/scene.hpp"
#include "plexus/fluid/solver.hpp"

using namespace plexus;
using namespace plexus::fluid;

namespace {

Geometry dense_box() {
  Geometry g;
  g.nx = 24;
  g.ny = 14;
  g.nz = 12;
  g.solid.assign(static_cast<std::size_t>(g.nx) * g.ny * g.nz, 0);
  for (auto& f : g.faces) f.kind = BoundaryKind::Periodic;
  return g;
}

void append(std::vector<double>& out, std::span<const double> v) { out.insert(out.end(), v.begin(), v.end()); }

int run(int argc, char** argv) {
  CLI::App app{"fluid-ranks-check"};
  std::string geometry_name, out_file, dx;
  int steps = 10;
  bool serial = false, capsule = false, round_robin = false;
  app.add_option("geometry", geometry_name)->required();
  app.add_option("--steps", steps);
  app.add_option("--out", out_file)->required();
  app.add_option("--dx", dx);
  app.add_flag("--serial", serial);
  app.add_flag("--capsule", capsule);
  app.add_flag("--round-robin", round_robin, "fluid brick b on rank b mod N, not the balanced decomposition");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  Geometry geo;
  FluidParams params;
  DeltaKernel kernel = DeltaKernel::Cosine4;
  if (geometry_name == "dense" || geometry_name == "dense19") {
    geo = dense_box();
    params.tau = 0.8;
    params.body_force = {1e-6, 2e-7, -1e-7};
    if (geometry_name == "dense19") {
      params.lattice = LatticeKind::D3Q19;
      params.collision = Collision::TRT;
    }
  } else {
    ConfigDocument doc = load_config_file(geometry_name);
    if (!dx.empty()) doc.root["domain"].as_table()->insert_or_assign("dx", dx);
    ConfigNode root(doc.root, "");
    const FluidScene scene = read_fluid_scene(root, std::filesystem::path(geometry_name).parent_path());
    geo = build_geometry(scene);
    params = scene.params;
    kernel = scene.kernel;
  }
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  auto solver = make_solver(geo, params);
  // Every cell off the rest state from the start (the same on every rank): a population that
  // crosses a cut then differs from its neighbour's from step 0, and an exchange left out shows.
  // An inlet-driven scene started at rest is uniform far from the inlet for many steps.
  for (std::int32_t cell : solver->fluid_slots()) {
    const std::array<int, 3> p = solver->coordinates(cell);
    const auto wave = [&](double a, double b, double c) { return std::sin(a * p[0] + b * p[1] + c * p[2] + 0.3); };
    solver->set_equilibrium(cell, params.rho0 * (1 + 1e-3 * wave(0.7, 1.3, 0.4)),
                            {1e-3 * wave(0.5, 0.9, 1.7), 1e-3 * wave(1.1, 0.3, 0.8), 1e-3 * wave(0.2, 1.9, 0.6)});
  }
  std::unique_ptr<FluidRanks> ranks;
  if (!serial) {
    std::vector<int> owner;  // round robin: nearly every link of every brick crosses ranks
    if (round_robin)
      for (std::size_t b = 0; b < solver->fluid_bricks().size(); ++b) owner.push_back(static_cast<int>(b % size));
    ranks = std::make_unique<FluidRanks>(MPI_COMM_WORLD, *solver, owner);
  }
  if (rank == 0 && ranks) {
    std::printf("fluid-ranks-check: %d ranks, %zu fluid cells, imbalance %.4f, halo %zu populations per step;"
                " per phase:", size, solver->fluid_cells(), ranks->decomposition().imbalance(),
                ranks->halo_populations_per_step());
    const HaloPlan plan = solver->halo_plan(ranks->decomposition().owner, size);
    for (const auto& phase : plan.sends) {
      std::size_t n = 0;
      for (const auto& list : phase) n += list.size();
      std::printf(" %zu", n);
    }
    std::printf("\n");
  }

  // The capsule: points on a sphere of radius 3 around the box centre, off the lattice nodes.
  std::vector<double> X, F, U;
  if (capsule) {
    const int n = 120;
    const double c[3] = {geo.nx / 2.0 + 0.3, geo.ny / 2.0 - 0.2, geo.nz / 2.0 + 0.1};
    for (int k = 0; k < n; ++k) {
      const double z = 1 - 2 * (k + 0.5) / n, r = std::sqrt(1 - z * z), phi = k * std::numbers::pi * (3 - std::sqrt(5.0));
      X.insert(X.end(), {c[0] + 3 * r * std::cos(phi), c[1] + 3 * r * std::sin(phi), c[2] + 3 * z});
    }
    F.resize(X.size());
    U.resize(X.size());
  }
  std::vector<double> record;
  for (int s = 0; s < steps; ++s) {
    if (capsule) {
      // A spring towards the ellipsoid stretched 1.5 times along x: the same on every rank.
      const double c[3] = {geo.nx / 2.0, geo.ny / 2.0, geo.nz / 2.0};
      for (std::size_t i = 0; i < X.size(); ++i) {
        const int a = static_cast<int>(i % 3);
        F[i] = -1e-4 * ((X[i] - c[a]) - (a == 0 ? 1.5 : 1.0) * (X[i] - c[a]) / 1.2);
      }
      spread_forces(kernel, X, F, *solver);
    }
    solver->step();
    if (capsule) {
      if (ranks) ranks->gather(solver->force_field().touched);
      if (rank == 0) interpolate_velocities(kernel, X, *solver, U);
      MPI_Bcast(U.data(), static_cast<int>(U.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
      for (std::size_t i = 0; i < X.size(); ++i) X[i] += 20 * U[i];  // moved along faster than the flow: they cross cuts
      append(record, U);
      solver->force_field().clear();
    }
  }
  if (ranks) ranks->gather_all();
  if (rank == 0) {
    std::vector<std::uint32_t> slots;
    const std::span<const double> f = solver->populations();
    for (std::int32_t cell : solver->fluid_slots()) {
      solver->state_slots(cell, slots);
      for (std::uint32_t i : slots) record.push_back(f[i]);
    }
    append(record, solver->velocity_field());
    append(record, solver->density_field());
    std::ofstream out(out_file, std::ios::binary);
    out.write(reinterpret_cast<const char*>(record.data()), static_cast<std::streamsize>(record.size() * sizeof(double)));
    if (!out) throw Error("fluid-ranks-check: cannot write " + out_file, "check the directory");
    std::printf("fluid-ranks-check: %zu values to %s, mass %.17g\n", record.size(), out_file.c_str(), solver->total_mass());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int code = 0;
  try {
    code = run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fluid-ranks-check: %s\n", e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  MPI_Finalize();
  return code;
}

// The fluid on N MPI ranks against one process, bit for bit (tests/fluid/mpi.cmake).
//   fluid-ranks-check GEOMETRY --steps N --out FILE [--serial] [--capsule] [--round-robin] [--storage]
//                     [--checkpoint DIR --at S] [--restart DIR]
// GEOMETRY: `dense` (a periodic box with a body force, D3Q27 BGK), `slab` (the same, 3 planes
// thick), `tall` (the same, 24 x 64 x 374), `dense19` (the dense box, D3Q19 TRT), or a scene file (its fluid: lattice, collision, tau, boundaries; `--dx` overrides the
// scene's). Every cell starts from the equilibrium of a smooth density and velocity wave. --capsule adds a sphere of immersed-boundary points near the box centre, spread and
// interpolated every step and moved by the interpolated velocity (the coupled step of DESIGN.md
// without the membrane: the force is a spring pulling each point towards an ellipsoid, so the
// points cross the cuts between ranks). --round-robin deals the bricks out one by one, so that
// every kind of link (periodic, walls, inlet, outlet) crosses ranks. --serial runs the plain solver (no decomposition);
// without it the solver is distributed over the ranks of MPI_COMM_WORLD. Rank 0 writes FILE:
// the state (the populations the next step reads) of every fluid cell in storage order, the
// velocity and density fields, the stability check's worst cell, and with --capsule the
// interpolated velocities of every step;
// two runs agree if and only if the files are byte for byte equal. --checkpoint DIR --at S: after
// S steps the run writes DIR/fluid.h5 (--serial: one process's populations, as plexus-fluid's
// fluid.h5) or each rank DIR/fluid_r<k>.h5 (FluidTeam::checkpoint's files) and goes on; --restart DIR
// starts from that checkpoint instead (load_start, as plexus-fluid restarts) and runs to N steps.
// Without --serial the solver is built without populations (Storage::deferred) and each rank
// allocates, initialises or loads only its own bricks.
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
#include "plexus/io/checkpoint.hpp"
#include "plexus/fluid/ranks.hpp"
#include "plexus/fluid/scene.hpp"
#include "plexus/fluid/solver.hpp"
#include "start.hpp"

using namespace plexus;
using namespace plexus::fluid;

namespace {

// slab: 3 z-planes, fewer than the ranks of the 4-rank run, so rank 3 writes no band of the output
// (FluidRanks::band_planes) and still takes part in every exchange. tall: 24 x 64 x 374, whose
// halves on 2 ranks hold arrays with one process's stride modulo 2 MiB (LbmSolver::held_stride:
// 339984 slots a direction on both ranks, 14720 and 11648 more than the least).
Geometry dense_box(const std::string& name) {
  Geometry g;
  g.nx = 24;
  g.ny = name == "tall" ? 64 : 14;
  g.nz = name == "slab" ? 3 : name == "tall" ? 374 : 12;
  g.solid.assign(static_cast<std::size_t>(g.nx) * g.ny * g.nz, 0);
  for (auto& f : g.faces) f.kind = BoundaryKind::Periodic;
  return g;
}

void append(std::vector<double>& out, std::span<const double> v) { out.insert(out.end(), v.begin(), v.end()); }

std::vector<double> gather_bands(const std::vector<double>& band, int rank, int size) {
  const int mine = static_cast<int>(band.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), at(static_cast<std::size_t>(size), 0);
  MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  for (int r = 1; r < size; ++r) at[r] = at[r - 1] + counts[r - 1];
  std::vector<double> whole(rank == 0 ? static_cast<std::size_t>(at[size - 1] + counts[size - 1]) : 0);
  MPI_Gatherv(band.data(), mine, MPI_DOUBLE, whole.data(), counts.data(), at.data(), MPI_DOUBLE, 0, MPI_COMM_WORLD);
  return whole;
}

// --storage: the largest population array each rank ever allocated (StorageReport::
// peak_population_bytes: at start-up, at a restart and after) against one process's, S1: at most
// S1 (1 + imbalance) / N for its share plus its ghost layer, the bricks it holds but does not own
// as the partition reports them (held_bricks(), each Q 8 lanes doubles), plus the padding of one
// array (16 slots a direction), plus 1/8 where the held arrays keep one process's stride modulo
// 2 MiB (LbmSolver::held_stride; the tall box's do). Exits 1 naming the rank that holds more.
// Mutations run (docs/fluid.md): FluidSolver::distribute() keeping the whole array (hold() of every
// stored brick) fails on every rank; so does building the whole solver and then distributing it
// (make_solver ignoring Storage::deferred: the start-up before this check was added).
// The force field's largest arrays (StorageReport::peak_force_field_bytes) at most 25 B (3 doubles
// and a flag) a slot of the rank's held bricks, 8 a brick: its share and ghost layer again, never
// one process's. Mutations run (docs/fluid.md): distribute() sizing the force field to every
// stored slot again (force_.hold(held_brick_, brick_key_.size()) in LbmSolver::hold) fails all
// four runs on every rank, and so does the constructor's force_.resize(stride_) with
// Storage::deferred too (the field whole from the start); fluid_ranks_capsule passes with both.
int check_storage(const FluidSolver& solver, const Decomposition& d, int rank, int size) {
  const std::uint64_t mine[3] = {solver.storage().peak_population_bytes, solver.storage().peak_force_field_bytes,
                                 solver.storage().population_stride};
  const std::size_t whole_bytes = solver.storage().stored_populations * sizeof(double);  // one process's
  std::vector<std::uint64_t> peaks(3 * static_cast<std::size_t>(size));
  MPI_Gather(mine, 3, MPI_UINT64_T, peaks.data(), 3, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  if (rank != 0) return 0;
  const std::size_t q = solver.params().lattice == LatticeKind::D3Q19 ? 19 : 27;
  const double brick_bytes = 8.0 * q * 8, padding = 16.0 * q * 8;
  const std::vector<std::vector<std::uint32_t>> held = solver.held_bricks(d.owner, size);
  std::vector<std::size_t> owned(static_cast<std::size_t>(size), 0);
  for (int r : d.owner) ++owned[static_cast<std::size_t>(r)];
  int code = 0;
  const double whole_force = 25.0 * double(whole_bytes) / (8.0 * q);  // one process's: 25 B a stored slot
  for (int r = 0; r < size; ++r) {
    const std::uint64_t held_bytes_r = peaks[3 * static_cast<std::size_t>(r)], force = peaks[3 * static_cast<std::size_t>(r) + 1],
                        stride = peaks[3 * static_cast<std::size_t>(r) + 2];
    std::printf("fluid-ranks-check: rank %d stores %llu slots a direction for %zu held bricks (%zu slots; one process %zu)\n",
                r, static_cast<unsigned long long>(stride), held[r].size(), 8 * held[r].size(),
                solver.storage().stored_populations / q);
    const double force_bound = 25.0 * 8 * double(held[r].size());
    std::printf("fluid-ranks-check: rank %d held at most %.1f KiB of force field (one process %.1f KiB: %.3f): bound "
                "%.1f KiB (%zu held bricks)\n",
                r, force / 1024.0, whole_force / 1024, double(force) / whole_force, force_bound / 1024, held[r].size());
    if (double(force) > force_bound) {
      std::printf("fluid-ranks-check: rank %d holds more force field than its held bricks'\n", r);
      code = 1;
    }
    const std::size_t ghost = held[r].size() - owned[r];
    const double share = double(whole_bytes) * (1 + d.imbalance()) / size, halo = brick_bytes * double(ghost);
    // Up to 1/8 more where the held arrays keep one process's stride modulo 2 MiB (LbmSolver::held_stride).
    const double bound = (share + halo) * 9 / 8 + padding;
    std::printf("fluid-ranks-check: rank %d held at most %.1f KiB of populations (one process %.1f KiB: %.3f); its share "
                "1/%d %s %.1f KiB, its ghost layer %zu bricks %.1f KiB (%.3f of one process): bound %.1f KiB\n",
                r, held_bytes_r / 1024.0, whole_bytes / 1024.0, double(held_bytes_r) / double(whole_bytes), size,
                d.imbalance() > 0 ? "(with the imbalance)" : "", share / 1024, ghost, halo / 1024, halo / double(whole_bytes),
                bound / 1024);
    if (double(held_bytes_r) > bound) {
      std::printf("fluid-ranks-check: rank %d holds more than its share and ghost layer\n", r);
      code = 1;
    }
  }
  return code;
}

int run(int argc, char** argv) {
  CLI::App app{"fluid-ranks-check"};
  std::string geometry_name, out_file, dx;
  int steps = 10, at = -1;
  std::string checkpoint_dir, restart_dir;
  bool serial = false, capsule = false, round_robin = false, storage = false, overlap = false;
  app.add_option("geometry", geometry_name)->required();
  app.add_option("--steps", steps);
  app.add_option("--out", out_file)->required();
  app.add_option("--dx", dx);
  app.add_flag("--serial", serial);
  app.add_flag("--capsule", capsule);
  app.add_flag("--round-robin", round_robin, "fluid brick b on rank b mod N, not the balanced decomposition");
  app.add_flag("--overlap", overlap, "the sweep overlapped with the halo exchange (plexus-fluid --overlap)");
  app.add_flag("--storage", storage, "check each rank's population storage against its share and halo");
  app.add_option("--checkpoint", checkpoint_dir, "write a checkpoint into this directory after --at steps");
  app.add_option("--at", at);
  app.add_option("--restart", restart_dir, "start from the checkpoint in this directory");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  Geometry geo;
  FluidParams params;
  DeltaKernel kernel = DeltaKernel::Cosine4;
  if (geometry_name == "dense" || geometry_name == "dense19" || geometry_name == "slab" || geometry_name == "tall") {
    geo = dense_box(geometry_name);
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
  if (capsule && !(checkpoint_dir.empty() && restart_dir.empty()))
    throw Error("fluid-ranks-check: --capsule with a checkpoint", "checkpoint and restart without the capsule");
  auto solver = make_solver(geo, params, serial ? Storage::whole : Storage::deferred);
  std::unique_ptr<FluidRanks> ranks;
  if (!serial) {
    std::vector<int> owner;  // round robin: nearly every link of every brick crosses ranks
    if (round_robin)
      for (std::size_t b = 0; b < solver->fluid_bricks().size(); ++b) owner.push_back(static_cast<int>(b % size));
    ranks = std::make_unique<FluidRanks>(MPI_COMM_WORLD, *solver, owner);
    ranks->overlap(overlap);
  }
  const auto owns = [&](std::int32_t cell) { return !ranks || ranks->decomposition().owner[solver->brick_of(cell)] == rank; };
  if (!restart_dir.empty()) {
    const bool whole = std::filesystem::exists(std::filesystem::path(restart_dir) / "fluid.h5");
    const StartFrom from{whole ? StartFrom::whole_file : StartFrom::rank_files,
                         whole ? std::filesystem::path(restart_dir) / "fluid.h5" : std::filesystem::path(restart_dir)};
    const std::size_t owned = ranks ? ranks->decomposition().cells_per_rank[static_cast<std::size_t>(rank)] : solver->fluid_cells();
    load_start(from, *solver, rank, size, owned);
  } else {
    // Every cell off the rest state from the start (the same on every rank): a population that
    // crosses a cut then differs from its neighbour's from step 0, and an exchange left out shows.
    // An inlet-driven scene started at rest is uniform far from the inlet for many steps.
    for (std::int32_t cell : solver->fluid_slots()) {
      if (!owns(cell)) continue;
      const std::array<int, 3> p = solver->coordinates(cell);
      const auto wave = [&](double a, double b, double c) { return std::sin(a * p[0] + b * p[1] + c * p[2] + 0.3); };
      solver->set_equilibrium(cell, params.rho0 * (1 + 1e-3 * wave(0.7, 1.3, 0.4)),
                              {1e-3 * wave(0.5, 0.9, 1.7), 1e-3 * wave(1.1, 0.3, 0.8), 1e-3 * wave(0.2, 1.9, 0.6)});
    }
  }
  if (ranks) {  // the plan's populations per phase, every rank counting its own lists
    const HaloPlan plan = solver->halo_plan(ranks->decomposition().owner, size, rank);
    std::uint64_t per_phase[HaloPlan::phases] = {};
    for (int phase = 0; phase < HaloPlan::phases; ++phase)
      for (int to = 0; to < size; ++to) per_phase[phase] += plan.between(phase, rank, to).size();
    MPI_Allreduce(MPI_IN_PLACE, per_phase, HaloPlan::phases, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    if (rank == 0) {
      std::printf("fluid-ranks-check: %d ranks, %zu fluid cells, imbalance %.4f, halo %zu populations per step;"
                  " per phase:", size, solver->fluid_cells(), ranks->decomposition().imbalance(),
                  ranks->halo_populations_per_step());
      for (std::uint64_t n : per_phase) std::printf(" %llu", static_cast<unsigned long long>(n));
      std::printf("\n");
    }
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
  while (solver->steps_done() < steps) {
    if (solver->steps_done() == at && !checkpoint_dir.empty()) {
      std::filesystem::create_directories(checkpoint_dir);
      if (ranks) {
        const FluidRanks::OwnedStates mine = ranks->owned_states();
        write_rank_file(std::filesystem::path(checkpoint_dir) / rank_file(rank), mine.cells, mine.states, *solver, rank,
                        size, at);
      } else if (rank == 0) {
        io::CheckpointWriter w(std::filesystem::path(checkpoint_dir) / "fluid.h5");
        w.write("populations", solver->populations(), {solver->populations().size()});
        w.set_attribute("steps_done", static_cast<std::int64_t>(solver->steps_done()));
        w.commit();
      }
      MPI_Barrier(MPI_COMM_WORLD);
    }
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
  std::vector<double> states, velocity, density;
  // The stability check's worst cell (on several ranks the reduction over them): its Mach number
  // and index. Mutation run (docs/fluid.md): FluidRanks::worst_cell() returning each rank's own
  // worst cell, without the MPI_Allreduce, fails 7 of the 8 cases (not the pillar channel, whose
  // worst cell rank 0 owns on 2, 3 and 4 ranks).
  const WorstCell worst = ranks ? ranks->worst_cell() : solver->worst_cell();
  if (ranks) {
    states = ranks->gather_states();
    // Each rank's band of the fields as plexus-fluid writes it (FluidRanks::field_band), put
    // together here on rank 0 in rank order: the bands tile the box.
    const FluidRanks::Band band = ranks->field_band();
    velocity = gather_bands(band.velocity, rank, size);
    density = gather_bands(band.density, rank, size);
  } else {
    std::vector<std::uint32_t> slots;
    const std::span<const double> f = solver->populations();
    for (std::int32_t cell : solver->fluid_slots()) {
      solver->state_slots(cell, slots);
      for (std::uint32_t i : slots) states.push_back(f[i]);
    }
    velocity = solver->velocity_field();
    density = solver->density_field();
  }
  if (rank == 0) {
    record.insert(record.end(), {worst.mach, double(worst.index), double(worst.not_finite)});
    append(record, states);
    append(record, velocity);
    append(record, density);
    std::ofstream out(out_file, std::ios::binary);
    out.write(reinterpret_cast<const char*>(record.data()), static_cast<std::streamsize>(record.size() * sizeof(double)));
    if (!out) throw Error("fluid-ranks-check: cannot write " + out_file, "check the directory");
    double mass = 0;
    for (double v : states) mass += v;
    std::printf("fluid-ranks-check: %zu values to %s, mass %.17g\n", record.size(), out_file.c_str(), mass);
  }
  if (storage && ranks) return check_storage(*solver, ranks->decomposition(), rank, size);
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

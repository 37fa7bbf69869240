// plexus: the launcher.
//   plexus check SCENE.toml            validate without running; print lattice and membrane numbers
//                [--mask-out FILE]     and write a mask scene's segmented section as a PNG
//   plexus run SCENE.toml --out DIR    start the coupler and the participants the scene needs on this
//                                      machine, relay their output, stop them cleanly
//   plexus run ... --spin-up FILE      start from the developed flow in FILE (a spin_up.h5 of the same fluid)
//   plexus run --restart DIR           resume the run in DIR from its last checkpoint
//   plexus meshes SCENE.toml --out DIR   the cells' reference meshes into DIR/reference_meshes/ (plexus
//                                      run writes them; for a coupler started by hand)
//   plexus spin-up SCENE.toml --out DIR  only the fluid's spin-up, into DIR/spin_up.h5 (plexus run
//                                      does it first for inlet-driven scenes with cells)
//   plexus table DIR                   the time-point table of a run (also printed at the end of plexus run)
//   plexus compare DIR --frames F --pixel-size "0.5 um"  the cross-section against segmented frames
// On separate nodes, start plexus-coupler, plexus-fluid and plexus-membrane by hand instead
// (README, "Running on several nodes").
#include <CLI/CLI.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "plexus/common/config.hpp"
#include "plexus/coupler/scene.hpp"
#include "plexus/fluid/contact.hpp"
#include "plexus/fluid/mask.hpp"
#include "plexus/fluid/partition.hpp"
#include "plexus/fluid/solver.hpp"
#include "plexus/fluid/scene.hpp"
#include "plexus/fluid/spin_up.hpp"
#include "plexus/io/checkpoint.hpp"
#include "plexus/io/checksum.hpp"
#include "plexus/io/manifest.hpp"
#include "plexus/io/files.hpp"
#include "plexus/membrane/dynamics.hpp"
#include "plexus/membrane/measures.hpp"
#include "plexus/membrane/mobility.hpp"
#include "plexus/membrane/reference_mesh.hpp"
#include "plexus/membrane/scene.hpp"
#include "plexus/membrane/topology.hpp"
#include "process.hpp"
#include "report.hpp"

namespace fs = std::filesystem;
using namespace plexus;

namespace {

// A mesh's nodes in lattice coordinates of g (3 values per node).
std::vector<double> lattice_positions(const fluid::Geometry& g, const membrane::Positions& v) {
  std::vector<double> lattice(v.size());
  for (Eigen::Index n = 0; n < v.cols(); ++n)
    for (int a = 0; a < 3; ++a) lattice[3 * n + a] = (v(a, n) - g.origin[a]) / g.dx;
  return lattice;
}

// Refuses cells that start inside a wall, a pillar or another cell (a membrane node there is
// outside the fluid: the immersed boundary cannot move it back), naming the cell and the fix.
void check_cell_placement(const fluid::Geometry& g, const membrane::MembraneScene& ms) {
  for (std::size_t i = 0; i < ms.cells.size(); ++i) {
    const auto& v = ms.cells[i].mesh.vertices;
    const std::size_t inside = fluid::points_in_solid(g, lattice_positions(g, v));
    if (inside > 0)
      throw ConfigError("cells[" + std::to_string(i) + "]",
                        "cell " + std::to_string(i) + " starts with " + std::to_string(inside) + " of " +
                            std::to_string(v.cols()) + " membrane nodes inside solid cells (a wall or pillar)",
                        "move its center further from the walls and pillars, make it smaller, or rotate it to fit "
                        "the vessel (write the solid mask with [output] fluid = [\"solid\"] to see the geometry)");
  }
  for (std::size_t i = 0; i < ms.cells.size(); ++i)
    for (std::size_t j = 0; j < ms.cells.size(); ++j) {
      if (i == j) continue;
      const auto& a = ms.cells[i].mesh;
      const auto& b = ms.cells[j].mesh.vertices;
      const membrane::Vec3 lo = a.vertices.rowwise().minCoeff(), hi = a.vertices.rowwise().maxCoeff();
      std::size_t inside = 0;
      for (Eigen::Index n = 0; n < b.cols(); ++n) {
        const membrane::Vec3 p = b.col(n);
        if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
        inside += membrane::winding_number(a, p) > 0.5;
      }
      if (inside > 0)
        throw ConfigError("cells[" + std::to_string(j) + "]",
                          "cell " + std::to_string(j) + " starts with " + std::to_string(inside) + " of " +
                              std::to_string(b.cols()) + " membrane nodes inside cell " + std::to_string(i),
                          "move the centers of cells " + std::to_string(i) + " and " + std::to_string(j) +
                              " apart until their surfaces do not intersect");
    }
}

// Whether the scene's fluid is spun up before the run: [fluid] spin_up, by default for an
// inlet-driven scene with cells (the cells are released into the developed flow).
// The cells' reference meshes, which the coupler attaches to the membrane's WELCOME
// (docs/protocol.md 4.1.2), into DIR/reference_meshes/: built here, where the membrane's generators
// are linked, since the coupler knows no mechanics. With keep_existing, a file already there stays.
// Returns the number of cells.
std::size_t write_reference_meshes(const fs::path& scene_path, const fs::path& dir, bool keep_existing) {
  const ConfigDocument doc = load_config_file(scene_path.string());
  ConfigNode root(doc.root, "");
  const membrane::MembraneScene m = membrane::read_membrane_scene(root, scene_path.parent_path());
  for (std::size_t i = 0; i < m.cells.size(); ++i) {
    const fs::path path = dir / membrane::reference_mesh_name(i);
    if (keep_existing && fs::exists(path)) continue;
    fs::create_directories(path.parent_path());
    io::write_file_atomically(path, membrane::reference_mesh_text(m.cells[i].mesh));
  }
  return m.cells.size();
}

bool wants_spin_up(const fluid::FluidScene& f, bool has_cells) {
  const bool inlet = f.faces[0].kind == fluid::BoundaryKind::VelocityInlet;
  return f.spin_up.value_or(inlet && has_cells) && inlet;
}

// A stiff membrane (the implicit update) is resolved by the immersed boundary only where its mesh
// is as coarse as the fluid grid and its nodes keep half a cell from the walls: node-scale modes
// finer than the kernel cannot relax through the fluid and hold large, cancelling forces, and a
// node within half a cell of a halfway bounce-back wall spreads them onto the wall's first fluid
// cells. Both drive a spurious flow (docs/validation.md, "Mesh spacing and wall gap of a stiff
// membrane": the seed's cell at edge 0.5 dx, 0.3 dx from a wall, 15 times the flow).
void warn_stiff_resolution(const fluid::Geometry& g, const membrane::MembraneScene& ms) {
  const fluid::WallDistance distance(g, 2.0);
  for (std::size_t i = 0; i < ms.cells.size(); ++i) {
    const auto& mesh = ms.cells[i].mesh;
    double edges = 0;
    for (const auto& t : mesh.triangles)
      for (int k = 0; k < 3; ++k) edges += (mesh.vertices.col(t[k]) - mesh.vertices.col(t[(k + 1) % 3])).norm();
    // Every edge of the closed mesh is a side of two triangles: the mean side is the mean edge.
    const double edge = edges / (3.0 * mesh.triangles.size()) / g.dx;
    if (edge < 0.7)
      std::cout << "          warning: cell " << i << "'s mean mesh edge is " << edge
                << " dx: with a stiff membrane, modes finer than the kernel hold large forces that drive a "
                   "spurious flow (docs/validation.md, \"Mesh spacing and wall gap\"); use fewer subdivisions "
                   "or a coarser dx for an edge near 1 dx\n";
    double closest = 1e300;
    std::size_t near = 0;
    const std::vector<double> lattice = lattice_positions(g, mesh.vertices);
    for (std::size_t n = 0; n + 2 < lattice.size(); n += 3) {
      const double d = distance.at(&lattice[n]);
      closest = std::min(closest, d);
      near += d < 0.5;
    }
    if (near > 0)
      std::cout << "          warning: cell " << i << " starts with " << near << " membrane nodes within 0.5 dx of "
                << "a wall (closest " << closest << " dx): a stiff membrane there drives a spurious flow "
                << "(docs/validation.md, \"Mesh spacing and wall gap\"); move it at least 0.5 dx away\n";
  }
}

// Options of the spin-up for this scene: the charging tau, the run's tau, and a field change
// below 0.1 % per millisecond of the run, measured over 200 to 1000 steps (the change falls
// monotonically, so the rate over a shorter interval is the conservative one).
fluid::SpinUpOptions spin_up_options(const fluid::FluidScene& f, const fluid::Geometry& g) {
  fluid::SpinUpOptions o;
  o.run_tau = f.params.tau;
  o.fast_tau = f.spin_up_tau.value_or(fluid::fast_spin_up_tau(g, o.run_tau));
  const double steps_per_ms = 1e-3 / f.units.dt();
  o.change_interval = std::clamp<std::int64_t>(std::llround(steps_per_ms), 200, 1000);
  o.change_tolerance = 1e-3 * double(o.change_interval) / steps_per_ms;
  return o;
}

// Runs the fluid alone to a developed flow (fluid/spin_up.hpp) and writes DIR/spin_up.h5: the
// populations at the run's tau, which plexus-fluid starts from at t = 0.
// What a spin-up depends on: the scene's [domain], [geometry], [boundaries] and [fluid] as TOML and
// the bytes of the fluid's attached files (the mask image), FNV-1a hashed. Stored in spin_up.h5 so
// that `plexus run --spin-up FILE` reuses a developed flow only for the same fluid.
std::string fluid_fingerprint(const fs::path& scene_path) {
  const ConfigDocument doc = load_config_file(scene_path.string());
  toml::table fluid_part;
  for (const char* section : {"domain", "geometry", "boundaries", "fluid"})
    if (const toml::node* n = doc.root.get(section)) fluid_part.insert(section, *n);
  std::ostringstream text;
  text << fluid_part;
  std::uint64_t hash = 1469598103934665603ull;
  for (const auto& file : coupler::attached_files(doc.root, "fluid")) {
    std::ifstream in(scene_path.parent_path() / file, std::ios::binary);
    for (char c; in.get(c);) hash = (hash ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    text << "\n# " << file;
  }
  text << "\n# files fnv1a64 " << std::hex << hash << "\n";
  return text.str();
}

// Reuses a spin-up made by `plexus spin-up` (or by an earlier run) for the same fluid: copies it
// to out/spin_up.h5 after comparing its fingerprint with the scene's.
void reuse_spin_up(const fs::path& scene_path, const fs::path& file, const fs::path& out) {
  std::string stored;
  try {
    stored = io::CheckpointReader(file).string_attribute("fluid_scene");
  } catch (const Error& e) {
    throw Error("--spin-up " + file.string() + ": " + e.message(),
                "give the spin_up.h5 that `plexus spin-up` or an earlier `plexus run` wrote");
  }
  if (stored != fluid_fingerprint(scene_path))
    throw Error("--spin-up " + file.string() + " was made for another fluid: the scene's [domain], [geometry], "
                "[boundaries], [fluid] or mask image differ from those it was spun up with",
                "run without --spin-up (the run spins up itself), or make one with plexus spin-up SCENE --out DIR");
  fs::copy_file(file, out / "spin_up.h5", fs::copy_options::overwrite_existing);
  std::cout << "plexus: spin-up reused from " << file.string() << "\n";
}

void spin_up(const fs::path& scene_path, const fs::path& out) {
  const ConfigDocument doc = load_config_file(scene_path.string());
  ConfigNode root(doc.root, "");
  fluid::FluidScene f = fluid::read_fluid_scene(root, scene_path.parent_path());
  if (f.faces[0].kind != fluid::BoundaryKind::VelocityInlet)
    throw Error("the scene has no inlet: a spin-up develops an inlet-driven flow", "remove [fluid] spin_up");
  const fluid::Geometry g = fluid::build_geometry(f);
  const fluid::SpinUpOptions o = spin_up_options(f, g);
  fluid::FluidParams fast = f.params;
  fast.tau = o.fast_tau;
  auto solver = fluid::make_solver(g, fast);
  const auto start = std::chrono::steady_clock::now();
  const bool terminal = isatty(STDOUT_FILENO);
  std::int64_t last_print = 0;
  const auto r = fluid::spin_up(*solver, o, [&](std::int64_t steps, double uniformity) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (terminal) {
      std::printf("\rspin-up: %lld steps, %.0f s, flux uniformity %.3f %%   ", static_cast<long long>(steps), s,
                  100 * uniformity);
      std::fflush(stdout);
    } else if (steps - last_print >= 10000) {
      std::printf("spin-up: %lld steps, %.0f s, flux uniformity %.3f %%\n", static_cast<long long>(steps), s,
                  100 * uniformity);
      std::fflush(stdout);
      last_print = steps;
    }
  });
  if (terminal) std::printf("\n");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "plexus: " << r.summary() << " (" << seconds << " s)\n";
  if (!r.converged)
    throw Error("the fluid's spin-up did not converge within " + std::to_string(o.max_steps) + " steps (" + r.summary() +
                    ")",
                "check the geometry for dead ends and the outlet, or raise [fluid] spin_up_tau towards the run's tau");
  fs::create_directories(out);
  io::CheckpointWriter w(out / "spin_up.h5");
  const auto p = solver->populations();
  w.write("populations", p, {p.size()});
  w.set_attribute("steps_done", static_cast<std::int64_t>(solver->steps_done()));
  w.set_attribute("tau", f.params.tau);
  w.set_attribute("cells", static_cast<std::int64_t>(g.cell_count()));
  w.set_attribute("fluid_cells", static_cast<std::int64_t>(g.fluid_count()));
  w.set_attribute("flux_uniformity", r.flux_uniformity);
  w.set_attribute("change", r.change);
  w.set_attribute("fluid_scene", fluid_fingerprint(scene_path));
  w.commit();
}

// Validates every section of the scene (what each participant will read) and prints the numbers.
// For a mask scene, prints what the segmentation did and, if mask_out is given, writes the
// segmented section there (fluid white) for the user to compare with the image.
// The step number of an exchange every k fluid steps, from that of one step (mobility.hpp): a force
// held for k steps gives its nodes the momentum of k steps, and the mean velocity over them is
// (k + 1)/2 times that of one step (inertially, before viscosity spreads it: an upper bound),
// which the membrane applies over k dt. docs/protocol.md 4.2.2, docs/validation.md.
double exchange_step_number(double step_number, std::int64_t k) { return step_number * double(k) * double(k + 1) / 2; }

// exchange_interval = "auto": the largest k up to 64 whose step number stays at or below 1/2, where
// explicit Euler damps the fastest membrane mode monotonically by at least half per exchange.
std::int64_t auto_exchange_interval(double step_number) {
  std::int64_t k = 1;
  while (k < 64 && exchange_step_number(step_number, k + 1) <= 0.5) ++k;
  return k;
}

// The fluid's decomposition over `ranks` MPI ranks (docs/fluid.md, "Running the fluid on several
// ranks"): the balance of fluid cells and the populations that cross between ranks each step.
void print_fluid_ranks(const fluid::Geometry& g, const fluid::FluidParams& params, int ranks) {
  const auto solver = fluid::make_solver(g, params);
  const fluid::Decomposition d = fluid::decompose(*solver, ranks);
  const fluid::HaloPlan plan = solver->halo_plan(d.owner, ranks);
  std::size_t most = 0, messages = 0;  // the busiest rank's populations and messages sent per step
  for (int from = 0; from < ranks; ++from) {
    std::size_t sent = 0, sends = 0;
    for (int phase = 0; phase < fluid::HaloPlan::phases; ++phase)
      for (int to = 0; to < ranks; ++to) {
        sent += plan.between(phase, from, to).size();
        sends += !plan.between(phase, from, to).empty();
      }
    most = std::max(most, sent / 2);
    messages = std::max(messages, (sends + 1) / 2);
  }
  const std::size_t halo = plan.populations_per_step();
  const std::size_t q = params.lattice == fluid::LatticeKind::D3Q19 ? 19 : 27;
  std::printf("fluid ranks: %d (bricks by fluid cells along a Morton curve over %s): %zu to %zu fluid cells a rank, "
              "imbalance %.2f %%\n"
              "             halo %zu populations = %.1f KiB per step (%.2f %% of the %zu populations a step "
              "updates), the busiest rank sends %.1f KiB, at most %zu messages a rank\n",
              ranks, d.curve == fluid::Curve::rows ? "rows" : "cells", *std::min_element(d.cells_per_rank.begin(), d.cells_per_rank.end()),
              *std::max_element(d.cells_per_rank.begin(), d.cells_per_rank.end()), 100 * d.imbalance(), halo,
              8.0 * halo / 1024, 100.0 * halo / (double(q) * solver->fluid_cells()), q * solver->fluid_cells(),
              8.0 * most / 1024, messages);
  // The populations each rank holds once distributed: its bricks and their ghost layer
  // (FluidSolver::held_bricks), each array padded by 16 slots as one process's.
  const std::vector<std::vector<std::uint32_t>> held = solver->held_bricks(d.owner, ranks);
  std::vector<std::size_t> owned(static_cast<std::size_t>(ranks), 0);
  for (int r : d.owner) ++owned[static_cast<std::size_t>(r)];
  const fluid::StorageReport whole = solver->storage();
  const double mib = 1024.0 * 1024.0, brick_bytes = 8.0 * double(q) * 8;
  std::size_t fewest = SIZE_MAX, most_held = 0, least_ghost = SIZE_MAX, most_ghost = 0;
  for (int r = 0; r < ranks; ++r) {
    fewest = std::min(fewest, held[r].size());
    most_held = std::max(most_held, held[r].size());
    least_ghost = std::min(least_ghost, held[r].size() - owned[r]);
    most_ghost = std::max(most_ghost, held[r].size() - owned[r]);
  }
  const auto bytes = [&](std::size_t bricks) { return brick_bytes * double(bricks + 2); };  // + 16 slots of padding
  // The force field spans the held bricks as the populations do (ForceField::hold: 3 doubles and
  // a flag a slot). Not divided yet: the solid mask and fluid_index() (1 + 4 bytes a cell of the box).
  // The ghost layer counts every held brick the rank does not own: the other ranks' fluid bricks
  // across its cuts, and the solid and outside bricks around its own, which one process stores too.
  std::printf("             populations a rank %.2f to %.2f MiB (one process %.2f MiB: %.3f to %.3f of it, 1/%d = %.3f), "
              "the ghost layer (bricks held, not owned) %zu to %zu bricks (%.3f to %.3f)\n"
              "             force field a rank %.2f to %.2f MiB (one process %.2f MiB); held whole on every rank: "
              "the geometry and cell maps %.2f MiB\n",
              bytes(fewest) / mib, bytes(most_held) / mib, double(whole.population_bytes) / mib,
              bytes(fewest) / double(whole.population_bytes), bytes(most_held) / double(whole.population_bytes), ranks,
              1.0 / ranks, least_ghost, most_ghost, brick_bytes * double(least_ghost) / double(whole.population_bytes),
              brick_bytes * double(most_ghost) / double(whole.population_bytes),
              25.0 * 8 * double(fewest) / mib, 25.0 * 8 * double(most_held) / mib,
              25.0 * 8 * double(whole.held_bricks) / mib, 5.0 * double(g.cell_count()) / mib);
}

// Prints what the scene runs at and refuses what cannot run; `exchange_interval` (if given)
// receives the fluid steps per exchange, "auto" resolved.
int check(const fs::path& scene_path, const fs::path& mask_out = {}, int fluid_ranks = 0,
          std::int64_t* exchange_interval = nullptr) {
  const ConfigDocument doc = load_config_file(scene_path.string());
  ConfigNode root(doc.root, "");
  const fs::path dir = scene_path.parent_path();
  coupler::CouplerScene cs = coupler::read_coupler_scene(root, dir);
  for (const char* role : {"fluid", "membrane"}) coupler::attached_files(doc.root, role);  // refuses paths outside
  std::cout << "scene: " << (cs.name.empty() ? scene_path.stem().string() : cs.name) << "\n";
  double dt = 0, viscosity = 0, gamma = 0;
  std::int64_t k = cs.exchange_interval;  // fluid steps per exchange, "auto" resolved below
  fluid::Geometry g;
  fluid::FluidScene fs_;
  if (cs.has_fluid) {
    ConfigNode fluid_root(doc.root, "");
    fs_ = fluid::read_fluid_scene(fluid_root, dir);
    fluid::MaskSegmentation segmentation;
    g = fluid::build_geometry(fs_, &segmentation);
    if (fs_.shape == fluid::Shape::Mask) {
      std::cout << segmentation.summary();
      if (!mask_out.empty()) {
        if (mask_out.has_parent_path()) fs::create_directories(mask_out.parent_path());
        fluid::write_mask_png(mask_out.string(), segmentation.image());
        std::cout << "      segmented mask (" << segmentation.nx << " x " << segmentation.ny
                  << " px, one per cell, fluid white) written to " << mask_out.string() << "\n";
      }
    }
    const fluid::FluidReport r = fluid::report(fs_, &g);
    std::cout << fluid::format_report(r);
    if (fluid_ranks == 0) fluid_ranks = fs_.ranks;
    if (fluid_ranks > 1) {
      std::cout << std::flush;
      print_fluid_ranks(g, fs_.params, fluid_ranks);
      std::fflush(stdout);
    }
    dt = r.dt;
    viscosity = fs_.viscosity;
    // Characteristic shear rate for Ca: the wall shear rate, 4 U / L for a Poiseuille inlet of
    // peak U, 2 U / L between walls moving at +-U.
    gamma = fs_.peak_velocity > 0 ? 4 * fs_.peak_velocity / r.length : 2 * fs_.wall_velocity / r.length;
    if (wants_spin_up(fs_, cs.has_cells)) {
      // Charging to within 1/4 of the 0.5 % flux tolerance takes about ln(800) time constants.
      const fluid::SpinUpOptions o = spin_up_options(fs_, g);
      const double at_run = fluid::charging_steps(g, fs_.params.tau), at_fast = fluid::charging_steps(g, o.fast_tau);
      const double steps = std::log(800.0) * at_fast + 2 * o.change_interval;
      std::cout << "spin-up: charging time constant " << std::llround(at_run) << " steps = " << at_run * dt * 1e3
                << " ms at tau " << fs_.params.tau << "; charged at tau " << o.fast_tau << " in about "
                << std::llround(steps) << " steps (~" << std::llround(steps * double(g.fluid_count()) / 5e7)
                << " s at 50 million cell updates/s), then settled at the run's tau\n";
    }
  }
  if (cs.has_cells) {
    ConfigNode membrane_root(doc.root, "");
    membrane::MembraneScene ms = membrane::read_membrane_scene(membrane_root, dir);
    if (cs.has_fluid) {
      std::cout << membrane::format_report(ms, viscosity, dt);
      // Ca = mu gamma r / ks (validation-data.md section 1).
      const auto& v = ms.cells.front().mesh.vertices;
      const double radius = 0.5 * (v.rowwise().maxCoeff() - v.rowwise().minCoeff()).maxCoeff();
      std::cout << "          Ca = " << viscosity * gamma * radius / ms.moduli.ks << " (mu gamma r / ks, gamma = "
                << gamma << " 1/s, r = " << radius * 1e6 << " um), Re_p = " << fs_.density * gamma * radius * radius / viscosity
                << " (rho gamma r^2 / mu)\n";
      // Explicit Euler multiplies the fastest mode of the coupled step by 1 - S, S the explicit step
      // number (mobility.hpp): refuse at S >= 2, warn at S >= 1 (the mode oscillates as it decays).
      // On the stability map every run up to S = 1.66 was stable and every run from 2.25 blew up; the
      // relaxation-time margin did not separate them (docs/validation.md, "Stability map").
      const auto& mesh = ms.cells.front().mesh;
      const membrane::Membrane cell = membrane::make_membrane(mesh, membrane::build_topology(mesh), ms.moduli);
      const double dx = fs_.units.dx();
      membrane::StepMobility step_mobility(fs_.kernel, dx, dt / (fs_.density * dx * dx * dx));
      const double step_number = membrane::explicit_step_number(cell, mesh.vertices, step_mobility, dt);
      std::cout << "          explicit step number S = " << step_number
                << " (dt^2 lambda_max(G H) / (rho dx^3); explicit Euler is stable below 2)\n";
      k = cs.exchange_interval_auto ? auto_exchange_interval(step_number) : cs.exchange_interval;
      const double s_k = exchange_step_number(step_number, k);
      if (k > 1 || cs.exchange_interval_auto)
        std::cout << "          exchange every " << k << " fluid steps" << (cs.exchange_interval_auto ? " (auto)" : "")
                  << ": step number of an exchange S_" << k << " = " << s_k << " (k (k+1)/2 S; auto: the largest k <= 64 "
                  << "with S_k <= 0.5)\n";
      const std::string at = k > 1 ? "S_" + std::to_string(k) : "S";
      if (ms.implicit.step_response > 0)
        std::cout << "          implicit membrane update: the fluid's step mobility, beta = "
                  << ms.implicit.step_response << " (stable at any S; docs/validation.md, \"Stiff membranes\")\n";
      else if (s_k >= 2)
        throw Error("the explicit membrane update is unstable: its step number is " + at + " = " + std::to_string(s_k) +
                        " (the fastest membrane mode grows by |1 - S| > 1 per " + (k > 1 ? "exchange" : "step") + ")",
                    std::string(k > 1 ? "lower [coupling] exchange_interval (or set it to \"auto\"), or " : "") +
                        "set [membrane] update = \"implicit\" (stable at any S), or lower fluid.tau or refine domain.dx "
                        "(S ~ dt^2 / dx^3, dt = (tau - 1/2)/3 dx^2/nu), or soften the stiffest membrane modulus");
      else if (s_k >= 1)
        std::cout << "          warning: the explicit step number " << at << " = " << s_k
                  << " is above 1; the fastest membrane mode oscillates as it decays (lower fluid.tau, or "
                     "update = \"implicit\")\n";
      if (fs_.wall_strength_si > 0)
        std::cout << "contact: cell-wall repulsion within " << fs_.wall_range_si * 1e6 << " um of walls, strength "
                  << fs_.wall_strength_si * 1e12 << " pN" << (fs_.wall_defaults ? " (defaults: dx, 6 pi mu dx U)" : "")
                  << "\n";
      else
        std::cout << "contact: cell-wall repulsion off\n";
      if (fs_.wall_gap_si > 0)
        std::cout << "         no cell comes closer than " << fs_.wall_gap_si * 1e6 << " um (" << fs_.wall_gap
                  << " dx) to a wall: the cell as a whole is held (wall_gap)\n";
      check_cell_placement(g, ms);
      if (ms.implicit.step_response > 0) warn_stiff_resolution(g, ms);
    } else {
      std::cout << "membrane: " << ms.cells.size() << " cells, membrane only: quasi-static, "
                << (ms.loads ? ms.loads->forces.size() : 0) << " load steps\n";
    }
  }
  if (cs.duration && dt > 0)
    std::cout << "time: " << *cs.duration << " s = " << std::llround(*cs.duration / dt) << " steps"
              << (k > 1 ? ", " + std::to_string(std::llround(*cs.duration / (dt * double(k)))) + " exchanges" : "")
              << "\n";
  std::cout << "check: ok\n";
  if (exchange_interval) *exchange_interval = k;
  return 0;
}

fs::path find_program(const std::string& name) {
  const fs::path here = launcher::executable_dir();
  for (const fs::path& p : {here / name, here / ".." / "bin" / name})
    if (fs::exists(p)) return fs::canonical(p);
  throw Error("cannot find the program " + name + " next to " + here.string(), "build the project (./setup.sh build)");
}

// The fluid's command line under mpirun on `ranks` ranks of this machine (docs/fluid.md, "Running
// the fluid on several ranks"): oversubscribed and unbound, since the coupler and the membrane
// share the cores; as root, mpirun wants that said. PLEXUS_MPIRUN names another mpirun.
std::vector<std::string> under_mpirun(int ranks, std::vector<std::string> args) {
  const char* given = std::getenv("PLEXUS_MPIRUN");
  fs::path mpirun = given && *given ? given : "mpirun";
  if (mpirun.filename() == mpirun) {  // a bare name: looked up on PATH (the launcher execs a path)
    std::istringstream path(std::getenv("PATH") ? std::getenv("PATH") : "");
    for (std::string dir; std::getline(path, dir, ':');)
      if (!dir.empty() && access((fs::path(dir) / mpirun).c_str(), X_OK) == 0) {
        mpirun = fs::path(dir) / mpirun;
        break;
      }
  }
  if (access(mpirun.c_str(), X_OK) != 0)
    throw Error("the fluid is to run on " + std::to_string(ranks) + " ranks, but " + mpirun.string() +
                    " is not an executable mpirun",
                "install openmpi-bin (./setup.sh does), set PLEXUS_MPIRUN to your mpirun, or run the fluid on 1 rank");
  std::vector<std::string> command{mpirun.string(), "-np", std::to_string(ranks), "--oversubscribe", "--bind-to", "none"};
  if (geteuid() == 0) command.emplace_back("--allow-run-as-root");
  command.insert(command.end(), args.begin(), args.end());
  return command;
}

int run(fs::path scene_path, fs::path out, const fs::path& restart, std::string endpoint, double grace,
        bool overwrite, const fs::path& spin_up_file, mode_t dir_mode, int fluid_ranks) {
  if (!restart.empty()) {
    out = restart;
    scene_path = restart / "scene.toml";
    if (!fs::exists(scene_path))
      throw Error("no scene.toml in " + restart.string(), "give the run directory of an earlier plexus run");
  }
  if (restart.empty() && fs::exists(out / "scene.toml")) {
    if (!overwrite)
      throw Error("the run directory " + out.string() + " holds an earlier run",
                  "choose another --out, add --overwrite to replace it, or resume it with --restart " + out.string());
    fs::remove_all(out);
  }
  // The run directory is the user's alone unless --run-dir-mode says otherwise: the coupler's
  // log in it holds the session id, and its ipc:// socket lives there (docs/protocol.md 8.1).
  const bool created = !fs::exists(out);
  if (created) {
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    if (mkdir(out.c_str(), dir_mode) != 0 && errno != EEXIST)
      throw Error("cannot create the run directory " + out.string() + ": " + std::strerror(errno),
                  "check that its parent is writable, or choose another --out");
    chmod(out.c_str(), dir_mode);  // the mode as given, whatever the umask
  }
  // The numbers the run goes at, and a refusal before anything starts; a mask scene's segmented
  // section goes to DIR/geometry_mask.png.
  std::int64_t exchange_interval = 1;
  try {
    check(scene_path, restart.empty() ? out / "geometry_mask.png" : fs::path(), 0, &exchange_interval);
  } catch (...) {
    std::error_code ignored;
    if (created) fs::remove(out, ignored);  // a refused scene leaves no run directory (if still empty)
    throw;
  }
  const ConfigDocument doc = load_config_file(scene_path.string());
  ConfigNode root(doc.root, "");
  const coupler::CouplerScene cs = coupler::read_coupler_scene(root, scene_path.parent_path());
  if (!restart.empty()) {  // names, checksums and steps verified before any process starts (docs/output.md)
    std::vector<std::string> roles;
    if (cs.has_fluid) roles.push_back("fluid");
    if (cs.has_cells) roles.push_back("membrane/0");
    const auto c = io::verify_checkpoint(
        restart, {io::scene_sha256(scene_path, coupler::attached_files(doc.root)), roles, cs.steps, cs.duration});
    std::cout << "plexus: restarting from " << c.directory.string() << " (step " << c.step << ", verified)\n";
  }
  out = fs::canonical(out);
  if (restart.empty()) {
    // The run directory is self-contained: the scene and the files it reads, so that
    // `plexus run --restart` works from it alone.
    fs::copy_file(scene_path, out / "scene.toml", fs::copy_options::overwrite_existing);
    for (const char* role : {"fluid", "membrane"})
      for (const auto& file : coupler::attached_files(doc.root, role)) {
        fs::create_directories((out / file).parent_path());
        fs::copy_file(scene_path.parent_path() / file, out / file, fs::copy_options::overwrite_existing);
      }
  }
  // A restart keeps the run's own reference meshes (rewritten only if missing).
  if (cs.has_cells) write_reference_meshes(scene_path, out, !restart.empty());
  if (restart.empty() && cs.has_fluid) {
    ConfigNode fluid_root(doc.root, "");
    const fluid::FluidScene f = fluid::read_fluid_scene(fluid_root, scene_path.parent_path());
    if (!spin_up_file.empty())
      reuse_spin_up(scene_path, spin_up_file, out);
    else if (wants_spin_up(f, cs.has_cells))
      spin_up(scene_path, out);
  }
  if (endpoint.empty()) endpoint = cs.endpoint.empty() ? coupler::local_endpoint(out) : cs.endpoint;
  std::string connect = cs.connect.empty() ? endpoint : cs.connect;
  if (connect.rfind("tcp://*", 0) == 0) connect = "tcp://127.0.0.1" + connect.substr(7);

  // With CURVE on, the participants started here get their key pair and the coupler's public key.
  auto participant_args = [&](const char* program, const fs::path& key, const char* key_name) {
    std::vector<std::string> args{find_program(program).string(), "--connect", connect};
    if (!cs.curve) return args;
    if (key.empty())
      throw ConfigError(std::string("coupling.") + key_name, "CURVE is on and plexus run starts this participant here",
                        std::string("give its secret key file, e.g. ") + key_name + " = \"keys/" + key_name +
                            "\" (its public key in the .pub file beside it)");
    for (const std::string& a : {std::string("--curve-key"), fs::absolute(key).string(), std::string("--server-key"),
                                 fs::absolute(cs.server_key).string() + ".pub"})
      args.push_back(a);
    return args;
  };
  // Every command line is built (and refused) before anything starts.
  std::vector<std::string> coupler_args{find_program("plexus-coupler").string(), "--scene",
                                        fs::absolute(scene_path).string(), "--out", out.string(), "--endpoint", endpoint};
  if (!restart.empty()) coupler_args.push_back("--restart");
  if (cs.exchange_interval_auto)
    for (const std::string& a : {std::string("--exchange-interval"), std::to_string(exchange_interval)})
      coupler_args.push_back(a);
  std::vector<std::string> fluid_args, membrane_args;
  if (cs.has_fluid) fluid_args = participant_args("plexus-fluid", cs.fluid_key, "fluid_key");
  if (cs.has_fluid && fluid_ranks == 0) {  // not on the command line: the scene's [fluid] ranks
    ConfigNode fluid_root(doc.root, "");
    fluid_ranks = fluid::read_fluid_scene(fluid_root, scene_path.parent_path()).ranks;
  }
  if (cs.has_fluid && fluid_ranks > 1) fluid_args = under_mpirun(fluid_ranks, fluid_args);
  if (cs.has_cells) membrane_args = participant_args("plexus-membrane", cs.membrane_key, "membrane_key");
  std::vector<launcher::Child> children;
  children.push_back(launcher::spawn("coupler", coupler_args, out / "coupler.log"));
  if (cs.has_fluid) children.push_back(launcher::spawn("fluid", fluid_args, out / "fluid.log"));
  if (cs.has_cells) children.push_back(launcher::spawn("membrane/0", membrane_args, out / "membrane.log"));
  const auto failed = launcher::supervise(children, grace);
  if (failed.empty()) {
    std::cout << "plexus: run finished; results in " << out.string() << "\n";
    if (cs.has_cells && fs::exists(out / "cell_0.csv")) {
      try {
        report::print_table(out);
      } catch (const Error& e) {
        std::cout << "plexus: no time-point table: " << e.message() << "\n";
      }
    }
    return 0;
  }
  std::cout << "plexus: run FAILED (first failure: " << failed.front() << "); logs and the results written so far are in "
            << out.string() << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"plexus: red blood cells in microvessels (lattice Boltzmann + FEM membranes over ZeroMQ)"};
  app.require_subcommand(1);
  std::string scene;
  auto* check_cmd = app.add_subcommand("check", "validate a scene without running it");
  check_cmd->add_option("scene", scene, "scene file (TOML)")->required()->check(CLI::ExistingFile);
  std::string mask_out;
  check_cmd->add_option("--mask-out", mask_out, "write a mask scene's segmented section (PNG, fluid white) here");
  int check_ranks = 0;
  check_cmd->add_option("--fluid-ranks", check_ranks, "print the fluid's decomposition over N MPI ranks (default: [fluid] ranks)")
      ->check(CLI::Range(1, 4096));
  auto* run_cmd = app.add_subcommand("run", "run a scene on this machine");
  std::string out, restart, endpoint;
  double grace = 10;
  run_cmd->add_option("scene", scene, "scene file (TOML)")->check(CLI::ExistingFile);
  run_cmd->add_option("--out", out, "run directory (created)");
  run_cmd->add_option("--restart", restart, "resume the run in this directory from its last checkpoint")
      ->check(CLI::ExistingDirectory);
  run_cmd->add_option("--endpoint", endpoint, "coupler endpoint (default: ipc in the run directory)");
  run_cmd->add_option("--grace", grace, "seconds the others get to exit after one fails")->capture_default_str();
  int fluid_ranks = 0;
  run_cmd->add_option("--fluid-ranks", fluid_ranks, "run the fluid on N MPI ranks under mpirun (default: [fluid] ranks, 1)")
      ->check(CLI::Range(1, 4096));
  std::string spin_up_file;
  run_cmd->add_option("--spin-up", spin_up_file, "start from this developed flow (spin_up.h5 of the same fluid scene)")
      ->check(CLI::ExistingFile);
  auto* spin_cmd = app.add_subcommand("spin-up", "run the fluid alone to a developed flow, into DIR/spin_up.h5");
  std::string spin_scene, spin_out;
  spin_cmd->add_option("scene", spin_scene, "scene file (TOML)")->required()->check(CLI::ExistingFile);
  spin_cmd->add_option("--out", spin_out, "run directory")->required();
  bool overwrite = false;
  run_cmd->add_flag("--overwrite", overwrite, "replace an earlier run in the --out directory");
  std::string run_dir_mode = "0700";
  run_cmd->add_option("--run-dir-mode", run_dir_mode,
                      "mode of a new run directory (octal; its logs hold the session id, so 0700 by default)")
      ->capture_default_str();
  auto* meshes_cmd = app.add_subcommand(
      "meshes", "write the cells' reference meshes into DIR/reference_meshes/ (for a plexus-coupler started by hand)");
  std::string meshes_scene, meshes_out;
  meshes_cmd->add_option("scene", meshes_scene, "scene file (TOML)")->required()->check(CLI::ExistingFile);
  meshes_cmd->add_option("--out", meshes_out, "run directory (the coupler's --out)")->required();
  std::string table_run;
  auto* table_cmd = app.add_subcommand("table", "print and write the time-point table of a (finished or interrupted) run");
  table_cmd->add_option("run", table_run, "run directory")->required()->check(CLI::ExistingDirectory);
  auto* compare_cmd = app.add_subcommand("compare", "compare the cross-section area with segmented frames (seed Tables 1-2)");
  std::string compare_run, frames, pixel_size, colour = "light";
  int cell_id = 0;
  compare_cmd->add_option("run", compare_run, "run directory")->required()->check(CLI::ExistingDirectory);
  compare_cmd->add_option("--frames", frames, "folder of PNG masks named by time: 0ms.png, 8ms.png, 2.5ms.png")
      ->required()
      ->check(CLI::ExistingDirectory);
  compare_cmd->add_option("--pixel-size", pixel_size, "edge of one frame pixel, with a unit, e.g. \"0.5 um\"")->required();
  compare_cmd->add_option("--cell", colour, "the cell's pixels are light (gray > 0.5) or dark")
      ->check(CLI::IsMember({"light", "dark"}))
      ->capture_default_str();
  compare_cmd->add_option("--id", cell_id, "which cell of the run the frames show")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (*check_cmd) return check(scene, mask_out, check_ranks);
    if (*table_cmd) return report::print_table(table_run);
    if (*compare_cmd) {
      const Quantity p = parse_quantity(pixel_size);
      if (!(p.dim == dim::length) || !(p.si > 0))
        throw Error("--pixel-size \"" + pixel_size + "\" is not a positive length", "give it with a unit, e.g. \"0.5 um\"");
      const report::Comparison c = report::compare(compare_run, frames, p.si, colour == "light", cell_id);
      io::write_file_atomically(fs::path(compare_run) / "compare.csv", report::comparison_csv(c));
      std::cout << report::comparison_text(c) << "(written to " << (fs::path(compare_run) / "compare.csv").string()
                << ")\n";
      return 0;
    }
    if (*meshes_cmd) {
      // A run directory made here is private, as plexus run and plexus-coupler make it (its logs
      // will hold the session id, docs/protocol.md 8.1).
      if (!fs::exists(meshes_out)) {
        if (fs::path(meshes_out).has_parent_path()) fs::create_directories(fs::path(meshes_out).parent_path());
        if (mkdir(meshes_out.c_str(), 0700) != 0 && errno != EEXIST)
          throw Error("cannot create " + meshes_out + ": " + std::strerror(errno), "check that its parent is writable");
      }
      const std::size_t n = write_reference_meshes(meshes_scene, meshes_out, false);
      std::cout << "plexus: " << n << " reference meshes in " << (fs::path(meshes_out) / "reference_meshes").string()
                << "\n";
      return 0;
    }
    if (*spin_cmd) {
      check(spin_scene);
      spin_up(spin_scene, spin_out);
      return 0;
    }
    if (restart.empty() && (scene.empty() || out.empty())) {
      std::cerr << "plexus run: give SCENE.toml and --out DIR, or --restart DIR\n";
      return 2;
    }
    std::size_t used = 0;
    unsigned long mode = 01000;
    try {
      mode = std::stoul(run_dir_mode, &used, 8);
    } catch (const std::exception&) {
    }
    if (run_dir_mode.empty() || used != run_dir_mode.size() || mode > 0777 || !(mode & S_IRWXU))
      throw Error("--run-dir-mode '" + run_dir_mode + "' is not an octal mode that lets you in",
                  "give e.g. --run-dir-mode 0750 (the group may read the run) or 0700 (the default)");
    return run(scene, out, restart, endpoint, grace, overwrite, spin_up_file, static_cast<mode_t>(mode), fluid_ranks);
  } catch (const Error& e) {
    std::cerr << "plexus: error: " << e.message() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "plexus: error: " << e.what() << "\n";
    return 1;
  }
}

// Lattice Boltzmann throughput against the memory roofline, and run time against error.
//
// 1. Memory bandwidth from a STREAM-like triad a = b + s c, counted as the 32 bytes per element
//    it really moves (read b, c; write-allocate and write a).
// 2. MLUPS (million fluid-cell updates per second) for D3Q19/D3Q27 x BGK/TRT, without force and
//    with a body force on every cell, on a dense box and on a plexus-like box with ~35 % solid
//    pillars, on 1 and 2 threads; the roofline is bandwidth / (2 Q 8 bytes): 432 B per update
//    for D3Q27, 304 B for D3Q19 (AA pattern, populations only; the brick table adds 36 B per 8
//    cells, see docs/fluid.md). For the pillar box, the step time against the dense box's.
// 3. Accuracy: force-driven plane Poiseuille and square duct, L2 error against the analytic
//    solutions (validation-data.md §5) and the seconds to reach steady state.
// 4. A scene's geometry (`--scene FILE [--dx 0.5um]`): the scene's lattice, collision and tau,
//    its storage (stored bricks, ghosts, link copies per fluid cell) and its MLUPS per fluid
//    cell against the dense box's, the two timed in alternation in one process run, so that the
//    machine's load changes both alike; the ratio is the median of the per-pair ratios.
// Best and median of several repetitions, the triad measured next to each case. Not a test:
// run it with bench/run_all.sh, or `plexus-bench-lbm throughput` / `accuracy` for one part.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "plexus/common/config.hpp"
#include "plexus/common/error.hpp"
#include "plexus/fluid/scene.hpp"
#include "plexus/fluid/solver.hpp"
#include "bench_boxes.hpp"

using namespace plexus::fluid;
using plexus::bench::dense_box;
using plexus::bench::pillar_box;
using plexus::ConfigDocument;
using plexus::ConfigNode;
using plexus::load_config_file;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Rate {
  double best, median;
};

Rate best_and_median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v.back(), v[v.size() / 2]};
}

// The last-level cache of this machine (this VM reports a 512 MiB L3): working sets must exceed
// it several times to measure the memory, not the cache.
std::size_t llc_bytes() {
  const long s = sysconf(_SC_LEVEL3_CACHE_SIZE);
  return s > 0 ? static_cast<std::size_t>(s) : std::size_t(32) << 20;
}

// Triad bandwidth in bytes/s with the current thread count; the three arrays together are at
// least 4 times the last-level cache (and at least 3 x 256 MiB).
Rate triad_bandwidth(int repetitions) {
  const std::size_t n = std::max(std::size_t(1) << 25, 4 * llc_bytes() / 24);
  std::vector<double> a(n), b(n, 1.0), c(n, 2.0);
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k) a[k] = 0.0;  // first touch by the threads that use it
  std::vector<double> rates;
  for (int r = 0; r < repetitions; ++r) {
    const auto t0 = Clock::now();
#pragma omp parallel for schedule(static)
    for (std::size_t k = 0; k < n; ++k) a[k] = b[k] + 3.0 * c[k];
    rates.push_back(32.0 * n / seconds_since(t0));
  }
  if (a[n / 2] != 7.0) std::printf("triad result wrong\n");
  return best_and_median(rates);
}

Rate mlups(const Geometry& geo, LatticeKind lattice, Collision collision, bool forced, int repetitions) {
  FluidParams p;
  p.lattice = lattice;
  p.collision = collision;
  p.tau = 0.8;
  if (forced) p.body_force = {1e-6, 0, 0};
  auto s = make_solver(geo, p);
  const int steps = 10;  // even: as many AA even as odd steps
  for (int t = 0; t < 2; ++t) s->step();
  std::vector<double> rates;
  for (int r = 0; r < repetitions; ++r) {
    const auto t0 = Clock::now();
    for (int t = 0; t < steps; ++t) s->step();
    rates.push_back(double(s->fluid_cells()) * steps / seconds_since(t0) / 1e6);
  }
  return best_and_median(rates);
}

const char* name(LatticeKind l) { return l == LatticeKind::D3Q19 ? "D3Q19" : "D3Q27"; }
const char* name(Collision c) { return c == Collision::BGK ? "BGK" : "TRT"; }
int q(LatticeKind l) { return l == LatticeKind::D3Q19 ? 19 : 27; }

// The box edge whose D3Q27 populations (Q 8 bytes per cell) are twice the last-level cache,
// rounded up to a multiple of 8: the lattice streams from memory, as the triad does. n = 64
// (56 MiB) instead measures the kernels in cache.
int out_of_cache_edge() {
  const double cells = 2.0 * double(llc_bytes()) / (27 * 8);
  return 8 * static_cast<int>(std::ceil(std::cbrt(cells) / 8));
}

void throughput(int n) {
  const int repetitions = 7;
  const Geometry dense = dense_box(n), pillars = pillar_box(n);
  std::printf("\n== Throughput: %d^3 box (D3Q27 state %.0f MiB, last-level cache %.0f MiB), tau 0.8, %d x 10 steps ==\n",
              n, double(n) * n * n * 27 * 8 / (1 << 20), double(llc_bytes()) / (1 << 20), repetitions);
  std::printf("force: none, or a body force on every cell (Guo forcing everywhere)\n");
  std::printf("ms/step: wall time of one step of the whole box (the pillar box updates only its fluid cells)\n");
  std::printf("pillar box: %.1f %% solid; vs dense: its ms/step over the dense box's (proportional: %.2f)\n",
              100 * (1 - pillars.fluid_fraction()), pillars.fluid_fraction());
  std::printf("roofline = triad median / (2 Q 8 B); fraction = MLUPS median / roofline\n");
  std::printf("%-7s %-5s %-4s %-5s %-8s %11s %11s %10s %10s %10s %9s %8s %8s\n", "threads", "lat", "coll", "force",
              "geometry", "triad best", "triad med", "MLUPS best", "MLUPS med", "roof MLUPS", "fraction", "ms/step",
              "vs dense");
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    for (LatticeKind lattice : {LatticeKind::D3Q27, LatticeKind::D3Q19})
      for (Collision collision : {Collision::BGK, Collision::TRT})
        for (bool forced : {false, true}) {
          double dense_ms = 0;
          for (const Geometry* geo : {&dense, &pillars}) {
            // The bandwidth next to each measurement: the machine's load changes within a run.
            const Rate bandwidth = triad_bandwidth(repetitions);
            const Rate rate = mlups(*geo, lattice, collision, forced, repetitions);
            const double roof = bandwidth.median / (2.0 * q(lattice) * 8) / 1e6;
            const double ms = 1e3 * double(geo->fluid_count()) / (rate.median * 1e6);
            if (geo == &dense) dense_ms = ms;
            std::printf("%-7d %-5s %-4s %-5s %-8s %11.2f %11.2f %10.2f %10.2f %10.2f %9.2f %8.2f", threads,
                        name(lattice), name(collision), forced ? "body" : "none", geo == &dense ? "dense" : "pillars",
                        bandwidth.best / 1e9, bandwidth.median / 1e9, rate.best, rate.median, roof,
                        rate.median / roof, ms);
            if (geo == &dense)
              std::printf("\n");
            else
              std::printf(" %8.2f\n", ms / dense_ms);
          }
        }
  }
}

double l2(const std::vector<double>& u, const std::vector<double>& exact) {
  double e = 0, r = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    e += (u[k] - exact[k]) * (u[k] - exact[k]);
    r += exact[k] * exact[k];
  }
  return std::sqrt(e / r);
}

// Steps until the velocity changes by less than 1e-10 of its maximum per 100 steps.
// Steps until the field changes by less than 1e-10 of its largest component per 100 steps;
// a benchmark row measured on a field that is still moving is refused.
void run_to_steady(FluidSolver& s) {
  std::vector<double> last = s.velocity_field();
  double change = 0, scale = 1e-300;
  for (int k = 0; k < 2000; ++k) {
    for (int t = 0; t < 100; ++t) s.step();
    std::vector<double> now = s.velocity_field();
    change = 0;
    scale = 1e-300;
    for (std::size_t i = 0; i < now.size(); ++i) {
      change = std::max(change, std::abs(now[i] - last[i]));
      scale = std::max(scale, std::abs(now[i]));
    }
    if (change < 1e-10 * scale) return;
    last.swap(now);
  }
  throw plexus::Error("accuracy case not steady after 200000 steps (change " + std::to_string(change / scale) +
                          " of the largest velocity per 100 steps)",
                      "raise the step limit of run_to_steady in bench/bench_lbm.cpp");
}

// Channel (duct = false: plane Poiseuille, n x 1 cross-section) or square duct n x n.
void accuracy_case(bool duct, int n, LatticeKind lattice, Collision collision) {
  const double tau = 0.8, nu = (tau - 0.5) / 3, a = n / 2.0;
  Geometry geo;
  geo.nx = 1;
  geo.ny = n;
  geo.nz = duct ? n : 1;
  geo.solid.assign(std::size_t(geo.ny) * geo.nz, 0);
  geo.face(Face::XMin).kind = geo.face(Face::XMax).kind = BoundaryKind::Periodic;
  if (!duct) geo.face(Face::ZMin).kind = geo.face(Face::ZMax).kind = BoundaryKind::Periodic;
  const double u_max = 0.02;
  const double g = duct ? u_max * nu / (0.294685 * a * a) : 8 * nu * u_max / (double(n) * n);
  FluidParams p;
  p.lattice = lattice;
  p.collision = collision;
  p.tau = tau;
  p.body_force = {g, 0, 0};
  omp_set_num_threads(1);
  auto s = make_solver(geo, p);
  const auto t0 = Clock::now();
  run_to_steady(*s);
  const double elapsed = seconds_since(t0);
  const std::vector<double> u = s->velocity_field();
  std::vector<double> num, exact;
  for (int z = 0; z < geo.nz; ++z)
    for (int y = 0; y < n; ++y) {
      num.push_back(u[3 * geo.index(0, y, z)]);
      if (!duct) {
        exact.push_back(g / (2 * nu) * (y + 0.5) * (n - 0.5 - y));
        continue;
      }
      const double yy = y + 0.5 - a, zz = z + 0.5 - a;
      double sum = 0;
      for (int k = 1; k < 80; k += 2) {
        const double kp = k * std::numbers::pi / (2 * a);
        sum += ((k - 1) / 2 % 2 ? -1.0 : 1.0) * (1 - std::cosh(kp * zz) / std::cosh(kp * a)) * std::cos(kp * yy) /
               (double(k) * k * k);
      }
      exact.push_back(16 * g * a * a / (nu * std::pow(std::numbers::pi, 3)) * sum);
    }
  std::printf("%-10s %5d %-5s %-4s %12.3e %9.3f\n", duct ? "duct" : "poiseuille", n, name(lattice), name(collision),
              l2(num, exact), elapsed);
}

void accuracy() {
  std::printf("\n== Run time against error: tau 0.8, u_max 0.02, 1 thread, to steady state ==\n");
  std::printf("%-10s %5s %-5s %-4s %12s %9s\n", "case", "n", "lat", "coll", "L2 error", "seconds");
  for (bool duct : {false, true})
    for (int n : duct ? std::vector<int>{8, 16, 32} : std::vector<int>{8, 16, 32, 64})
      for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27})
        for (Collision collision : {Collision::BGK, Collision::TRT}) accuracy_case(duct, n, lattice, collision);
}

double cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// Wall and CPU seconds of `steps` steps (an even number: as many AA even as odd steps).
struct Timing {
  double wall, cpu;
};
Timing time_steps(FluidSolver& s, int steps) {
  const double c0 = cpu_seconds();
  const auto t0 = Clock::now();
  for (int t = 0; t < steps; ++t) s.step();
  return {seconds_since(t0), cpu_seconds() - c0};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

void print_storage(const char* what, const FluidSolver& s) {
  const StorageReport r = s.storage();
  if (r.fluid_bricks == 0) return;  // a solver without the report
  const double n = double(r.fluid_cells), lanes = double(r.fluid_lanes) / double(r.fluid_bricks);
  const double stored = lanes * double(r.fluid_bricks + r.ghost_bricks);
  std::printf("%s: %zu fluid cells, bricks along %c: %zu fluid bricks (%.2f fluid cells per brick of %.0f), "
              "%zu ghost bricks\n",
              what, r.fluid_cells, "xyz"[r.brick_axis], r.fluid_bricks, n / double(r.fluid_bricks), lanes,
              r.ghost_bricks);
  std::printf("  per fluid cell: %.2f stored slots, %.2f swept lanes, %.2f ghost slots; %.2f bounce-back links "
              "(closed in the kernel, %.0f %% of the fluid bricks), %.2f links with a delta, %.2f periodic; "
              "%zu outlet cells\n",
              stored / n, double(r.fluid_lanes) / n, lanes * double(r.ghost_bricks) / n, double(r.bounce_links) / n,
              100.0 * double(r.wall_bricks) / double(r.fluid_bricks), double(r.moving_links) / n,
              double(r.scalar_links) / n, r.outlet_cells);
}

// The scene's fluid (lattice, collision, tau, boundaries, geometry; no cells, no IBM force) against
// the dense periodic box of the throughput part with the same lattice, collision and tau.
// profile_steps > 0: only the scene, that many steps on the current threads (for perf).
int scene_benchmark(const std::string& file, const std::string& dx, int repetitions, int profile_steps) {
  ConfigDocument doc = load_config_file(file);
  if (!dx.empty()) {
    toml::table* domain = doc.root["domain"].as_table();
    if (!domain) throw plexus::Error("scene " + file + " has no [domain] table", "give the scene's [domain] dx");
    domain->insert_or_assign("dx", dx);
  }
  ConfigNode root(doc.root, "");
  const FluidScene scene = read_fluid_scene(root, std::filesystem::path(file).parent_path());
  const Geometry geo = build_geometry(scene);
  if (profile_steps > 0) {
    auto sc = make_solver(geo, scene.params);
    print_storage("scene", *sc);
    const Timing t = time_steps(*sc, 2 * ((profile_steps + 1) / 2));
    std::printf("%d steps: %.3f ms/step wall, %.3f ms/step CPU, %.1f MLUPS\n", 2 * ((profile_steps + 1) / 2),
                1e3 * t.wall / profile_steps, 1e3 * t.cpu / profile_steps,
                double(sc->fluid_cells()) * profile_steps / t.wall / 1e6);
    return 0;
  }
  FluidParams dense_params = scene.params;
  dense_params.body_force = {0, 0, 0};
  const int n = out_of_cache_edge();
  const Geometry dense = dense_box(n);
  std::printf("\n== Scene %s at dx = %.3g um: %d x %d x %d cells, %zu fluid (%.1f %%), %s %s tau %.3g ==\n",
              file.c_str(), scene.units.dx() * 1e6, geo.nx, geo.ny, geo.nz, geo.fluid_count(),
              100 * geo.fluid_fraction(), name(scene.params.lattice), name(scene.params.collision), scene.params.tau);
  std::printf("against the dense periodic %d^3 box, same lattice, collision and tau; %d pairs of runs in alternation\n",
              n, repetitions);
  std::printf("MLUPS per fluid cell (wall; CPU: fluid cells x steps / process CPU seconds, all threads)\n");
  std::printf("%-7s %10s %10s %10s %10s %8s %8s %9s %9s\n", "threads", "dense", "scene", "dense CPU", "scene CPU",
              "ratio", "ratio CPU", "dense ms", "scene ms");
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    auto box = make_solver(dense, dense_params);
    auto sc = make_solver(geo, scene.params);
    if (threads == 1) {
      print_storage("  dense box", *box);
      print_storage("  scene", *sc);
    }
    // Steps per timing: about as long as the dense box's 10 steps.
    const int dense_steps = 10;
    const int scene_steps =
        2 * std::max(1, static_cast<int>(double(dense_steps) * double(dense.fluid_count()) / double(geo.fluid_count()) / 2));
    time_steps(*box, 2);
    time_steps(*sc, 2);
    std::vector<double> d, s, dc, sc_cpu, ratio, ratio_cpu;
    for (int r = 0; r < repetitions; ++r) {
      const Timing td = time_steps(*box, dense_steps), ts = time_steps(*sc, scene_steps);
      d.push_back(double(box->fluid_cells()) * dense_steps / td.wall / 1e6);
      s.push_back(double(sc->fluid_cells()) * scene_steps / ts.wall / 1e6);
      dc.push_back(double(box->fluid_cells()) * dense_steps / td.cpu / 1e6);
      sc_cpu.push_back(double(sc->fluid_cells()) * scene_steps / ts.cpu / 1e6);
      ratio.push_back(s.back() / d.back());
      ratio_cpu.push_back(sc_cpu.back() / dc.back());
    }
    std::printf("%-7d %10.1f %10.1f %10.1f %10.1f %8.3f %8.3f %9.3f %9.3f\n", threads, median(d), median(s), median(dc),
                median(sc_cpu), median(ratio), median(ratio_cpu), 1e3 * double(box->fluid_cells()) / median(d) / 1e6,
                1e3 * double(sc->fluid_cells()) / median(s) / 1e6);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

// plexus-bench-lbm --scene FILE [--dx 0.5um] [--repetitions 9]: the scene against the dense box;
// with --steps N the scene alone for N steps (a profiler's run).
// plexus-bench-lbm [throughput] [throughput-cache] [accuracy]: the named parts; without arguments
// throughput (a box beyond the last-level cache) and accuracy. throughput-cache: the 64^3 box.
int main(int argc, char** argv) {
  const char* wait_policy = std::getenv("OMP_WAIT_POLICY");
  std::printf("plexus-bench-lbm: lattice Boltzmann (AA pattern, sparse fluid cells), up to %d threads, "
              "OMP_WAIT_POLICY=%s\n",
              omp_get_max_threads(), wait_policy ? wait_policy : "(unset)");
  if (argc > 2 && std::strcmp(argv[1], "--scene") == 0) {
    std::string dx;
    int repetitions = 9, profile_steps = 0;
    for (int k = 3; k + 1 < argc; k += 2) {
      if (std::strcmp(argv[k], "--dx") == 0) dx = argv[k + 1];
      else if (std::strcmp(argv[k], "--repetitions") == 0) repetitions = std::max(1, std::atoi(argv[k + 1]));
      else if (std::strcmp(argv[k], "--steps") == 0) profile_steps = std::max(1, std::atoi(argv[k + 1]));
      else {
        std::fprintf(stderr, "plexus-bench-lbm: unknown option %s\n  usage: plexus-bench-lbm --scene FILE [--dx 0.5um] "
                             "[--repetitions 9] [--steps N: the scene alone, N steps]\n", argv[k]);
        return 2;
      }
    }
    try {
      return scene_benchmark(argv[2], dx, repetitions, profile_steps);
    } catch (const plexus::Error& e) {
      std::fprintf(stderr, "plexus-bench-lbm: %s\n", e.message().c_str());
      return 1;
    }
  }
  auto wanted = [&](const char* part) {
    if (argc == 1) return true;
    for (int k = 1; k < argc; ++k)
      if (std::strcmp(argv[k], part) == 0) return true;
    return false;
  };
  if (wanted("throughput")) throughput(out_of_cache_edge());
  if (argc > 1 && wanted("throughput-cache")) throughput(64);
  try {
    if (wanted("accuracy")) accuracy();
  } catch (const plexus::Error& e) {
    std::fprintf(stderr, "plexus-bench-lbm: %s\n  fix: %s\n", e.message().c_str(), e.fix().c_str());
    return 1;
  }
  return 0;
}

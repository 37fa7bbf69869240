// Membrane force evaluation time per step (one core), split by term: the median over
// repetitions of the time to compute the forces of one cell, for Evans-Fung cells of 642, 2562
// and 10242 nodes, with the human RBC moduli plus local and global area penalties (all terms on).
// "total" is membrane_forces (eq. 12): the fused triangle pass, the totals pre-pass and the hinge
// pass; the per-term columns call each add_*_forces alone.
//
//   plexus-bench-membrane                 the table (medians of 501 repetitions, 101 at 10242 nodes)
//   plexus-bench-membrane --once <nodes>  one evaluation of each term and of the total on that cell,
//                                         for instruction counts:
//     valgrind --tool=callgrind --callgrind-out-file=cg.out ./plexus-bench-membrane --once 2562
//     callgrind_annotate --inclusive=yes cg.out | grep plexus::membrane::
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <vector>

#include "plexus/membrane/forces.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/topology.hpp"

using namespace plexus::membrane;

namespace {

double median_microseconds(const std::function<void()>& evaluate, int repetitions) {
  std::vector<double> times;
  for (int r = 0; r < repetitions; ++r) {
    const auto start = std::chrono::steady_clock::now();
    evaluate();
    times.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
  }
  std::nth_element(times.begin(), times.begin() + repetitions / 2, times.end());
  return times[repetitions / 2];
}

struct Case {
  Mesh mesh;
  Membrane membrane;
  Positions x;  // a deformed shape, so that every term does its full work
};

Case make_case(int subdivisions) {
  Moduli moduli = human_rbc_moduli();
  moduli.local_area = 10e-6;
  moduli.global_area = 100e-6;
  Mesh mesh = evans_fung_rbc(subdivisions);
  Membrane membrane = make_membrane(mesh, build_topology(mesh), moduli);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  Positions x = mesh.vertices;
  for (int i = 0; i < x.cols(); ++i) x.col(i) += 0.05 * membrane.reference.mean_edge_length * Vec3(u(rng), u(rng), u(rng));
  return {std::move(mesh), std::move(membrane), std::move(x)};
}

using TermForces = double (*)(const Membrane&, const Positions&, Positions&);
constexpr TermForces terms[] = {add_shear_forces, add_volume_forces, add_local_area_forces, add_global_area_forces,
                                add_bending_forces};

int once(int nodes) {
  for (int subdivisions : {3, 4, 5}) {
    const Case c = make_case(subdivisions);
    if (c.mesh.vertex_count() != nodes) continue;
    Positions forces = Positions::Zero(3, c.x.cols());
    double sink = 0;
    for (TermForces term : terms) sink += term(c.membrane, c.x, forces);
    sink += membrane_forces(c.membrane, c.x, forces).total();
    std::printf("%d nodes: one evaluation of each term and of the total, energy checksum %g J\n", nodes, sink);
    return 0;
  }
  std::fprintf(stderr, "--once: no cell of %d nodes; use 642, 2562 or 10242\n", nodes);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--once") == 0) return once(std::atoi(argv[2]));
  std::printf("| nodes | shear (us) | volume (us) | local area (us) | global area (us) | bending (us) | total (us) |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int subdivisions : {3, 4, 5}) {
    const Case c = make_case(subdivisions);
    Positions forces = Positions::Zero(3, c.x.cols());
    const int repetitions = subdivisions == 5 ? 101 : 501;
    double sink = 0;
    double split[std::size(terms)];
    for (std::size_t k = 0; k < std::size(terms); ++k) {
      split[k] = median_microseconds([&] { sink += terms[k](c.membrane, c.x, forces); }, repetitions);
    }
    const double total =
        median_microseconds([&] { sink += membrane_forces(c.membrane, c.x, forces).total(); }, repetitions);
    std::printf("| %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", c.mesh.vertex_count(), split[0], split[1],
                split[2], split[3], split[4], total);
    std::fprintf(stderr, "%d nodes: energy checksum %g J (keeps the evaluations live)\n", c.mesh.vertex_count(), sink);
  }
}

// Membrane force evaluation time per step (one core), split by term: the median over
// repetitions of the time to compute the forces of one cell, for Evans-Fung cells of 642, 2562
// and 10242 nodes, with the human RBC moduli plus local and global area penalties (all terms on).
#include <algorithm>
#include <chrono>
#include <cstdio>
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

}  // namespace

int main() {
  Moduli moduli = human_rbc_moduli();
  moduli.local_area = 10e-6;
  moduli.global_area = 100e-6;
  std::printf("| nodes | shear (us) | volume (us) | local area (us) | global area (us) | bending (us) | total (us) |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int subdivisions : {3, 4, 5}) {
    const Mesh mesh = evans_fung_rbc(subdivisions);
    const Membrane membrane = make_membrane(mesh, build_topology(mesh), moduli);
    // A deformed shape, so that every term does its full work.
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-1, 1);
    Positions x = mesh.vertices;
    for (int i = 0; i < x.cols(); ++i) x.col(i) += 0.05 * membrane.reference.mean_edge_length * Vec3(u(rng), u(rng), u(rng));
    Positions forces = Positions::Zero(3, x.cols());
    const int repetitions = subdivisions == 5 ? 101 : 501;
    double sink = 0;
    auto time_term = [&](double (*term)(const Membrane&, const Positions&, Positions&)) {
      return median_microseconds([&] { sink += term(membrane, x, forces); }, repetitions);
    };
    const double shear = time_term(add_shear_forces), volume = time_term(add_volume_forces);
    const double local = time_term(add_local_area_forces), global = time_term(add_global_area_forces);
    const double bending = time_term(add_bending_forces);
    const double total = median_microseconds([&] { sink += membrane_forces(membrane, x, forces).total(); }, repetitions);
    std::printf("| %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", mesh.vertex_count(), shear, volume, local, global,
                bending, total);
    std::fprintf(stderr, "%d nodes: energy checksum %g J (keeps the evaluations live)\n", mesh.vertex_count(), sink);
  }
}

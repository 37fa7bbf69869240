// The fluid on MPI ranks against OpenMP threads (docs/fluid.md, "Running the fluid on several
// ranks"): MLUPS of one sweep, the halo bytes per step and the time in the exchange.
//   mpirun -np R plexus-bench-lbm-ranks [--geometry dense|pillars] [--edge N] [--steps S] [--repetitions K]
//                                       [--overlap] [--progress N] [--independent [--planes P]]
// --overlap: the sweep overlapped with the exchange (plexus-fluid --overlap; without it the
// exchange after the whole sweep, plexus-fluid's default and the baseline of bench/overlap.sh);
// --progress N: MPI_Testall every N interior bricks of the overlapped sweep (HaloExchange::progress_every).
// --independent: the ceiling of R processes, no exchange: each rank steps a plain solver of its own
// dense periodic box of edge x edge x P cells, P = edge/R unless --planes P (MLUPS of all ranks;
// on one rank with --planes, the layout study of docs/fluid.md).
// One rank: the plain solver on OMP_NUM_THREADS threads. Several: the solver distributed by
// FluidRanks, each rank on its own threads. The box of plexus-bench-lbm (dense periodic, or
// staggered pillars between y walls), D3Q27 BGK, tau 0.8, no force. Each repetition: S steps
// (even) between two barriers; MLUPS = fluid cells x S / wall time; the median and best of K.
// Communication: the largest rank's seconds in MpiHaloExchange (start, progress, finish) over its wall time
// (waiting for the other ranks included), and of them the copies into and out of the buffers.
// Memory: the largest rank's populations (StorageReport::population_bytes) against one process's,
// its force field's largest arrays (StorageReport::peak_force_field_bytes) against one process's
// (25 B a stored slot), and its resident and peak resident set (VmRSS, VmHWM of /proc/self/status) after the run; the
// start-up: the wall time from the geometry to a distributed solver at rest (the ranks build it
// without populations, Storage::deferred, and allocate their held bricks' only), the slowest rank.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <omp.h>

#include "plexus/fluid/ranks.hpp"
#include "plexus/fluid/solver.hpp"
#include "bench_boxes.hpp"

using namespace plexus::fluid;
using plexus::bench::dense_box;
using plexus::bench::pillar_box;

namespace {

// A line "Name:   1234 kB" of /proc/self/status, in MiB (0 where there is none).
double status_mib(const char* name) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(name, 0) == 0) return std::atof(line.c_str() + std::strlen(name) + 1) / 1024;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  std::string geometry = "dense";
  int edge = 128, steps = 20, repetitions = 7, planes = 0;
  bool overlap = false, independent = false;
  std::size_t progress_every = 0;
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--overlap")) overlap = true;
    else if (!std::strcmp(argv[k], "--independent")) independent = true;
    else if (k + 1 == argc) break;
    else if (!std::strcmp(argv[k], "--geometry")) geometry = argv[++k];
    else if (!std::strcmp(argv[k], "--edge")) edge = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--planes")) planes = std::max(1, std::atoi(argv[++k]));
    else if (!std::strcmp(argv[k], "--steps")) steps = 2 * std::max(1, std::atoi(argv[++k]) / 2);
    else if (!std::strcmp(argv[k], "--repetitions")) repetitions = std::max(1, std::atoi(argv[++k]));
    else if (!std::strcmp(argv[k], "--progress")) progress_every = static_cast<std::size_t>(std::atol(argv[++k]));
  }
  Geometry geo = geometry == "pillars" ? pillar_box(edge) : dense_box(edge);
  if (independent) {
    geo.nz = planes > 0 ? planes : edge / size;
    geo.solid.resize(std::size_t(geo.nx) * geo.ny * geo.nz);
  }
  const bool distribute = size > 1 && !independent;
  FluidParams p;
  p.tau = 0.8;
  MPI_Barrier(MPI_COMM_WORLD);
  const double start0 = MPI_Wtime();
  auto solver = make_solver(geo, p, distribute ? Storage::deferred : Storage::whole);
  const std::uint64_t whole_bytes = solver->storage().stored_populations * sizeof(double);
  std::unique_ptr<FluidRanks> ranks;
  if (distribute) {
    ranks = std::make_unique<FluidRanks>(MPI_COMM_WORLD, *solver);
    ranks->overlap(overlap, progress_every);
  }
  double start_up = MPI_Wtime() - start0, slowest_start = 0;
  MPI_Reduce(&start_up, &slowest_start, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  for (int s = 0; s < 4; ++s) solver->step();  // warm-up: first touch, huge pages
  std::vector<double> rates;
  double wall = 0;
  const double exchange0 = ranks ? ranks->halo().seconds_in_exchange() : 0,
               packing0 = ranks ? ranks->halo().seconds_packing() : 0;
  for (int r = 0; r < repetitions; ++r) {
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    for (int s = 0; s < steps; ++s) solver->step();
    MPI_Barrier(MPI_COMM_WORLD);
    const double t = MPI_Wtime() - t0;
    wall += t;
    rates.push_back(double(solver->fluid_cells()) * (independent ? size : 1) * steps / t / 1e6);
  }
  double exchange = ranks ? ranks->halo().seconds_in_exchange() - exchange0 : 0, most = 0;
  MPI_Reduce(&exchange, &most, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  double packing = ranks ? ranks->halo().seconds_packing() - packing0 : 0, most_packing = 0;
  MPI_Reduce(&packing, &most_packing, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  // The rank's own work: its cells over its wall time less its exchange (the slowest rank's).
  const double own_cells =
      double(ranks ? ranks->decomposition().cells_per_rank[static_cast<std::size_t>(rank)] : solver->fluid_cells());
  const double own_rate = own_cells * steps * repetitions / (wall - exchange) / 1e6;
  double slowest_rate = 0;
  MPI_Reduce(&own_rate, &slowest_rate, 1, MPI_DOUBLE, MPI_MIN, 0, MPI_COMM_WORLD);
  std::uint64_t bytes = ranks ? ranks->halo().bytes_sent_per_step() : 0, all = 0;
  MPI_Reduce(&bytes, &all, 1, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
  const double memory[5] = {solver->storage().population_bytes / 1048576.0, status_mib("VmRSS"), status_mib("VmHWM"),
                            solver->storage().peak_population_bytes / 1048576.0,
                            solver->storage().peak_force_field_bytes / 1048576.0};
  double largest[5];
  MPI_Reduce(memory, largest, 5, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  const double whole_force = 25.0 * double(solver->storage().stored_populations) / 27 / 1048576.0;  // D3Q27
  if (rank == 0) {
    std::sort(rates.begin(), rates.end());
    std::printf("%d rank(s) x %d thread(s), %s %dx%dx%d%s (%zu fluid cells), D3Q27 BGK, %d x %d steps: MLUPS median %.1f "
                "best %.1f; halo %.1f KiB/step (all ranks); exchange %.1f %% of the wall time (busiest rank)%s\n",
                size, omp_get_max_threads(), geometry.c_str(), geo.nx, geo.ny, geo.nz, independent ? " each" : "",
                solver->fluid_cells() * (independent ? size : 1), repetitions, steps,
                rates[rates.size() / 2], rates.back(), all / 1024.0, 100 * most / wall,
                independent ? " [independent plain solvers, no exchange]" : ranks ? "" : " [plain solver]");
    std::printf("  the slowest rank's own work (its cells over its wall time less its exchange): %.1f MLUPS; packing and "
                "unpacking the halo %.1f %% of the wall time (the rank that spends most)\n",
                slowest_rate, 100 * most_packing / wall);
    if (ranks)
      std::printf("  imbalance %.2f %%, %zu halo populations per step; overlap %s, progress every %zu bricks; rank 0: "
                  "%zu owned bricks, boundary %zu even, %zu odd\n",
                  100 * ranks->decomposition().imbalance(), ranks->halo_populations_per_step(), overlap ? "on" : "off",
                  progress_every, solver->storage().owned_bricks, solver->storage().boundary_bricks[0],
                  solver->storage().boundary_bricks[1]);
    std::printf("  memory of the largest rank: populations %.1f MiB (one process %.1f MiB: %.3f; largest array ever %.1f MiB), "
                "resident %.1f MiB, peak resident %.1f MiB; start-up %.2f s\n",
                largest[0], whole_bytes / 1048576.0, largest[0] * 1048576.0 / double(whole_bytes), largest[3], largest[1],
                largest[2], slowest_start);
    std::printf("  force field of the largest rank: %.1f MiB (one process %.1f MiB: %.3f)\n", largest[4], whole_force,
                largest[4] / whole_force);
  }
  MPI_Finalize();
  return 0;
}

// plexus-fluid on several MPI ranks (team.hpp).
#include "team.hpp"

#include <chrono>
#include <cstring>
#include <iostream>
#include <thread>
#include <tuple>
#include <string>
#include <type_traits>

#include "plexus/common/error.hpp"
#include "plexus/fluid/spin_up.hpp"

namespace plexus::fluid {

struct FluidTeam::FieldOrder {
  std::string dir;
  std::optional<std::int64_t> restart_step;
  std::int64_t step = 0;
  double time = 0;
  FieldOutput what;
};

#ifdef PLEXUS_HAVE_MPI
namespace {

template <class T>
void broadcast_value(T& v, MPI_Comm comm) {
  static_assert(std::is_trivially_copyable_v<T>);
  MPI_Bcast(&v, static_cast<int>(sizeof(T)), MPI_BYTE, 0, comm);
}

template <class T>
void broadcast_vector(std::vector<T>& v, MPI_Comm comm) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::uint64_t n = v.size();
  broadcast_value(n, comm);
  v.resize(n);
  MPI_Bcast(v.data(), static_cast<int>(n * sizeof(T)), MPI_BYTE, 0, comm);
}

// The geometry and parameters, from rank 0 to every rank (the same binary on every rank, so the
// plain structs go as bytes).
void broadcast_geometry(Geometry& g, FluidParams& p, DeltaKernel& kernel, MPI_Comm comm) {
  broadcast_value(g.nx, comm);
  broadcast_value(g.ny, comm);
  broadcast_value(g.nz, comm);
  broadcast_vector(g.solid, comm);
  broadcast_value(g.faces, comm);
  broadcast_vector(g.inlet_profile, comm);
  broadcast_value(g.origin, comm);
  broadcast_value(g.dx, comm);
  broadcast_value(p, comm);
  broadcast_value(kernel, comm);
}

}  // namespace

// The next command from rank 0: a non-blocking broadcast tested in a loop that yields the core
// (rank 0, the coupler and a membrane may share it: MPI's blocking calls poll) and, once rank 0
// has been quiet for 20 ms (waiting for a membrane, writing output), sleeps up to 1 ms a turn.
// Between two steps the wait is short, and a sleep there would add its length to every step.
int FluidTeam::next_command() {
  int op = 0;
  MPI_Request request;
  MPI_Ibcast(&op, 1, MPI_INT, 0, comm_, &request);
  int done = 0;
  const auto start = std::chrono::steady_clock::now();
  auto pause = std::chrono::microseconds(0);
  for (;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) break;
    if (std::chrono::steady_clock::now() - start < std::chrono::milliseconds(20)) {
      std::this_thread::yield();
    } else {
      pause = std::min(std::chrono::microseconds(1000), pause + std::chrono::microseconds(20));
      std::this_thread::sleep_for(pause);
    }
  }
  return op;
}

void FluidTeam::command(Op op) {
  int code = op;
  MPI_Request request;
  MPI_Ibcast(&code, 1, MPI_INT, 0, comm_, &request);  // matches the followers' MPI_Ibcast
  MPI_Wait(&request, MPI_STATUS_IGNORE);
}

namespace {
void broadcast_start(StartFrom& from, MPI_Comm comm) {
  broadcast_value(from.kind, comm);
  broadcast_value(from.flux, comm);
  std::string path = from.path.string();
  std::vector<char> text(path.begin(), path.end());
  broadcast_vector(text, comm);
  from.path = std::string(text.begin(), text.end());
}
}  // namespace

Started FluidTeam::start(const Geometry& geometry, const FluidParams& params, DeltaKernel kernel, FluidSolver& solver,
                         int check_interval, const StartFrom& from) {
  check_interval_ = check_interval;
  if (!several()) {
    Started s = load_start(from, solver, 0, 1, solver.fluid_cells());
    if (from.flux) std::tie(s.flux_uniformity, s.worst_plane) = flux_uniformity(solver);
    return s;
  }
  Geometry g = geometry;
  FluidParams p = params;
  StartFrom f = from;
  kernel_ = kernel;
  broadcast_geometry(g, p, kernel_, comm_);
  broadcast_value(check_interval_, comm_);
  int overlap = overlap_ ? 1 : 0;
  broadcast_value(overlap, comm_);
  broadcast_start(f, comm_);
  ranks_ = std::make_unique<FluidRanks>(comm_, solver);
  ranks_->overlap(overlap_);
  return load_here(f, solver);
}

// Every rank loads its part; the lowest rank that failed sends rank 0 its error, which rank 0
// throws (it alone can tell the coupler). The flux of each plane is the sum of the ranks' own
// (for the log: not the one process's order of summation).
Started FluidTeam::load_here(const StartFrom& from, FluidSolver& solver) {
  Started s;
  std::string cause, fix;
  int failed = size_;
  try {
    s = load_start(from, solver, rank_, size_, ranks_->decomposition().cells_per_rank[static_cast<std::size_t>(rank_)]);
  } catch (const Error& e) {
    failed = rank_;
    cause = e.what();
    fix = e.fix();
  } catch (const std::exception& e) {
    failed = rank_;
    cause = e.what();
  }
  MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MIN, comm_);
  if (failed < size_) {
    if (failed != 0 && (rank_ == failed || rank_ == 0)) {
      for (std::string* text : {&cause, &fix}) {
        std::uint64_t n = text->size();
        if (rank_ == failed) {
          MPI_Send(&n, 1, MPI_UINT64_T, 0, 0, comm_);
          MPI_Send(text->data(), static_cast<int>(n), MPI_CHAR, 0, 0, comm_);
        } else {
          MPI_Recv(&n, 1, MPI_UINT64_T, failed, 0, comm_, MPI_STATUS_IGNORE);
          text->resize(n);
          MPI_Recv(text->data(), static_cast<int>(n), MPI_CHAR, failed, 0, comm_, MPI_STATUS_IGNORE);
        }
      }
    }
    if (rank_ == 0) throw Error("fluid rank " + std::to_string(failed) + ": " + cause, fix);
    return s;
  }
  if (from.flux) {
    std::vector<double> rates(static_cast<std::size_t>(solver.geometry().nx));
    for (std::size_t x = 0; x < rates.size(); ++x) rates[x] = solver.flow_rate(static_cast<int>(x));
    MPI_Allreduce(MPI_IN_PLACE, rates.data(), static_cast<int>(rates.size()), MPI_DOUBLE, MPI_SUM, comm_);
    std::tie(s.flux_uniformity, s.worst_plane) = flux_uniformity(rates);
  }
  return s;
}

void FluidTeam::follow() {
  Geometry g;
  FluidParams p;
  StartFrom from;
  broadcast_geometry(g, p, kernel_, comm_);
  broadcast_value(check_interval_, comm_);
  int overlap = 0;
  broadcast_value(overlap, comm_);
  overlap_ = overlap != 0;
  broadcast_start(from, comm_);
  own_solver_ = make_solver(g, p, Storage::deferred);
  FluidSolver& solver = *own_solver_;
  ranks_ = std::make_unique<FluidRanks>(comm_, solver);
  ranks_->overlap(overlap_);
  load_here(from, solver);
  std::vector<double> positions, forces;
  for (;;) {
    const int op = next_command();
    switch (op) {
      case op_spread:
        broadcast_vector(positions, comm_);
        broadcast_vector(forces, comm_);
        spread_forces(kernel_, positions, forces, solver);
        break;
      case op_step:
        step_here(solver, check_interval_);
        solver.force_field().clear();  // rank 0 clears after its interpolation
        break;
      case op_write_fields: {
        FieldOrder order;
        broadcast_order(order, comm_);
        write_fields_here(order);
        break;
      }
      case op_checkpoint: {
        std::vector<char> dir;
        std::int64_t step = 0;
        broadcast_vector(dir, comm_);
        broadcast_value(step, comm_);
        write_checkpoint(std::string(dir.begin(), dir.end()), step);
        break;
      }
      case op_finish: return;
      default:
        throw Error("plexus-fluid rank " + std::to_string(rank_) + ": unknown command " + std::to_string(op) +
                        " from rank 0",
                    "run the same plexus-fluid binary on every rank");
    }
  }
}

std::size_t FluidTeam::spread(DeltaKernel kernel, std::span<const double> positions, std::span<const double> forces,
                              FluidSolver& solver) {
  if (several()) {
    command(op_spread);
    std::vector<double> x(positions.begin(), positions.end()), f(forces.begin(), forces.end());
    broadcast_vector(x, comm_);
    broadcast_vector(f, comm_);
  }
  return spread_forces(kernel, positions, forces, solver);
}

void FluidTeam::step(FluidSolver& solver) {
  if (!several()) return solver.step();
  command(op_step);
  step_here(solver, check_interval_);
}

void FluidTeam::step_here(FluidSolver& solver, int check_interval) {
  solver.step();
  if (check_interval > 0 && solver.steps_done() % check_interval == 0) worst_ = ranks_->worst_cell();
  ranks_->gather(solver.force_field().touched);  // each rank's own: the held cells it spread to
}

std::optional<Instability> FluidTeam::check_stability(const FluidSolver& solver) const {
  if (!several()) return solver.check_stability();
  return solver.instability(worst_);
}

void FluidTeam::broadcast_order(FieldOrder& order, MPI_Comm comm) {
  std::vector<char> dir(order.dir.begin(), order.dir.end());
  broadcast_vector(dir, comm);
  order.dir.assign(dir.begin(), dir.end());
  struct {
    std::int64_t restart_step, resumes, step;
    double time;
    FieldOutput what;
  } plain{order.restart_step.value_or(0), order.restart_step.has_value(), order.step, order.time, order.what};
  broadcast_value(plain, comm);
  order.restart_step.reset();
  if (plain.resumes) order.restart_step = plain.restart_step;
  order.step = plain.step;
  order.time = plain.time;
  order.what = plain.what;
}

std::string FluidTeam::write_fields(const std::string& dir, std::optional<std::int64_t> restart_step, std::int64_t step,
                                    double time, const FieldOutput& what) {
  FieldOrder order{dir, restart_step, step, time, what};
  command(op_write_fields);
  broadcast_order(order, comm_);
  return write_fields_here(order);
}

std::string FluidTeam::write_fields_here(const FieldOrder& order) {
  const FluidSolver& solver = ranks_->solver();
  const Geometry& g = solver.geometry();
  const io::UniformGrid grid{{std::size_t(g.nx), std::size_t(g.ny), std::size_t(g.nz)}, g.dx, g.origin};
  auto& writer = writers_.try_emplace(order.dir, comm_, order.dir, grid, io::Precision::float64, order.restart_step)
                     .first->second;
  const FieldOutput& what = order.what;
  FluidRanks::Band band;
  band.planes = ranks_->band_planes(rank_);
  if (what.velocity || what.pressure) band = ranks_->field_band();
  const std::size_t plane = std::size_t(g.nx) * std::size_t(g.ny), first = band.planes[0] * plane,
                    cells = (band.planes[1] - band.planes[0]) * plane;
  std::vector<io::NodeField> fields;
  if (what.velocity) {
    for (double& u : band.velocity) u *= what.velocity_scale;
    fields.push_back({"velocity", "m/s", 3, std::span<const double>(band.velocity)});
  }
  if (what.pressure) {
    for (std::size_t i = 0; i < cells; ++i)
      band.density[i] = output_pressure(g.solid[first + i], band.density[i], what.rho0, what.pressure_scale);
    fields.push_back({"pressure", "Pa", 1, std::span<const double>(band.density)});
  }
  if (what.solid) fields.push_back({"solid", "1", 1, std::span<const std::uint8_t>(g.solid).subspan(first, cells)});
  const std::string path = writer.write(order.step, order.time, fields, band.planes).string();
  const std::uint64_t peak = ranks_->output_bytes_peak();
  output_peaks_.resize(rank_ == 0 ? static_cast<std::size_t>(size_) : 0);
  MPI_Gather(&peak, 1, MPI_UINT64_T, output_peaks_.data(), 1, MPI_UINT64_T, 0, comm_);
  return path;
}

std::string FluidTeam::output_summary() {
  if (output_peaks_.empty()) return "";
  const Geometry& g = ranks_->solver().geometry();
  const std::uint64_t plane = std::uint64_t(g.nx) * std::uint64_t(g.ny), whole = 4 * sizeof(double) * g.cell_count();
  std::string text;
  for (int r = 0; r < size_; ++r) {
    const auto planes = ranks_->band_planes(r);
    char line[320];
    std::snprintf(line, sizeof line,
                  "fluid: output on rank %d of %d: at most %llu bytes of field buffers; its band planes %zu-%zu of %d "
                  "(%llu bytes a plane), the whole fields %llu bytes (4 doubles a cell)\n",
                  r, size_, static_cast<unsigned long long>(output_peaks_[static_cast<std::size_t>(r)]), planes[0],
                  planes[1], g.nz, static_cast<unsigned long long>(4 * sizeof(double) * plane),
                  static_cast<unsigned long long>(whole));
    text += line;
  }
  return text;
}

std::vector<std::string> FluidTeam::checkpoint(const std::string& dir, std::int64_t step) {
  command(op_checkpoint);
  std::vector<char> d(dir.begin(), dir.end());
  broadcast_vector(d, comm_);
  broadcast_value(step, comm_);
  write_checkpoint(dir, step);
  std::vector<std::string> files;
  for (int r = 0; r < size_; ++r) files.push_back(checkpoint_file(r));
  return files;
}

// A rank that cannot write throws, and run_ranks() aborts the job: the barrier is then never
// passed and no CHECKPOINT_DONE names a missing file.
void FluidTeam::write_checkpoint(const std::string& dir, std::int64_t step) {
  const FluidRanks::OwnedStates mine = ranks_->owned_states();
  write_rank_file(std::filesystem::path(dir) / checkpoint_file(rank_), mine.cells, mine.states, ranks_->solver(), rank_,
                  size_, step);
  MPI_Barrier(comm_);
}

void FluidTeam::finish() {
  if (!several() || finished_) return;
  finished_ = true;
  command(op_finish);
}

std::string FluidTeam::summary() const {
  if (!several()) return "fluid: 1 rank\n";
  char line[256];
  const Decomposition& d = ranks_->decomposition();
  std::snprintf(line, sizeof line,
                "fluid: %d ranks, bricks by fluid cells (Morton curve over %s): imbalance %.2f %%, halo %zu populations "
                "(%.1f KiB) per step\n",
                size_, d.curve == Curve::rows ? "rows" : "cells", 100 * d.imbalance(), ranks_->halo_populations_per_step(),
                ranks_->halo_populations_per_step() * 8.0 / 1024);
  return line;
}

int run_ranks(int& argc, char**& argv, const std::function<int(FluidTeam&)>& participant) {
  MPI_Init(&argc, &argv);
  FluidTeam team(MPI_COMM_WORLD);
  int code = 0;
  try {
    if (team.rank() == 0) {
      code = participant(team);
      if (code == 0) team.finish();
    } else {
      team.follow();
    }
  } catch (const Error& e) {
    std::cerr << "fluid rank " << team.rank() << ": error: " << e.message() << "\n";
    code = 1;
  } catch (const std::exception& e) {
    std::cerr << "fluid rank " << team.rank() << ": error: " << e.what() << "\n";
    code = 1;
  }
  if (code != 0) {
    std::cerr << "fluid rank " << team.rank() << " of " << team.size() << ": exits with " << code
              << "; aborting the other fluid ranks\n"
              << std::flush;
    MPI_Abort(MPI_COMM_WORLD, code);
  }
  MPI_Finalize();
  return code;
}

#else  // one rank, no MPI

int run_ranks(int&, char**&, const std::function<int(FluidTeam&)>& participant) {
  FluidTeam one;
  return participant(one);
}

Started FluidTeam::start(const Geometry&, const FluidParams&, DeltaKernel, FluidSolver& solver, int,
                         const StartFrom& from) {
  Started s = load_start(from, solver, 0, 1, solver.fluid_cells());
  if (from.flux) std::tie(s.flux_uniformity, s.worst_plane) = flux_uniformity(solver);
  return s;
}
void FluidTeam::follow() {}
std::size_t FluidTeam::spread(DeltaKernel kernel, std::span<const double> positions, std::span<const double> forces,
                              FluidSolver& solver) {
  return spread_forces(kernel, positions, forces, solver);
}
void FluidTeam::step(FluidSolver& solver) { solver.step(); }
void FluidTeam::step_here(FluidSolver& solver, int) { solver.step(); }
std::optional<Instability> FluidTeam::check_stability(const FluidSolver& solver) const { return solver.check_stability(); }
std::string FluidTeam::write_fields(const std::string&, std::optional<std::int64_t>, std::int64_t, double,
                                    const FieldOutput&) {
  throw Error("plexus-fluid: write_fields() of several ranks without MPI", "write with io::FluidSeriesWriter");
}
std::string FluidTeam::write_fields_here(const FieldOrder&) { return {}; }
std::string FluidTeam::output_summary() { return ""; }
std::vector<std::string> FluidTeam::checkpoint(const std::string&, std::int64_t) { return {}; }
void FluidTeam::write_checkpoint(const std::string&, std::int64_t) {}
void FluidTeam::finish() {}
void FluidTeam::command(Op) {}
std::string FluidTeam::summary() const { return "fluid: 1 rank\n"; }

#endif

}  // namespace plexus::fluid

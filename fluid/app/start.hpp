// Where plexus-fluid's populations start from (docs/fluid.md, "Start-up on several ranks"): read
// on every rank into its own solver, a piece at a time, so that no rank reads or holds the whole
// lattice's populations. Without MPI as well (one rank: the same code, the whole storage).
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>

#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

struct StartFrom {
  enum Kind : std::int32_t { rest = 0, whole_file = 1, rank_files = 2 };
  Kind kind = rest;
  // whole_file: a file of one process's populations ("populations", the whole storage, and
  // "steps_done": spin_up.h5, fluid.h5); rank_files: the directory of a checkpoint of several ranks.
  std::filesystem::path path;
  bool flux = false;  // report the flux uniformity of the flow (spin_up.h5)
};

struct Started {
  std::int64_t steps_done = 0;
  std::optional<std::int64_t> step;  // rank_files: the checkpoint's coupling step
  double flux_uniformity = 0;        // StartFrom::flux (spin_up.hpp, flux_uniformity)
  int worst_plane = 0;
};

// A checkpoint of several ranks: rank k's cells in dir / rank_file(k) (datasets `cells`, indices
// into fluid_slots(), and `states`, state_slots() order; attributes steps_done, step, rank, ranks,
// fluid_cells).
inline std::string rank_file(int rank) { return "fluid_r" + std::to_string(rank) + ".h5"; }
void write_rank_file(const std::filesystem::path& file, std::span<const std::int64_t> cells,
                     std::span<const double> states, const FluidSolver& solver, int rank, int ranks, std::int64_t step);

// Loads `from` into `solver` (this rank's of `ranks`, owning `owned_cells` fluid cells; built and
// distributed already). whole_file: this rank's held bricks of the whole storage, piece by piece
// (FluidSolver::restore_pieces). rank_files: with the checkpoint's rank count, this rank's own file
// if it holds exactly the cells this rank owns; otherwise every rank file, a piece of each at a
// time, keeping the cells this rank owns. Throws plexus::Error naming the file (a missing or
// foreign file, a cell missing or in two files, a value not finite). Started::flux_* are filled in
// by the caller (FluidTeam::start: a sum over the ranks).
Started load_start(const StartFrom& from, FluidSolver& solver, int rank, int ranks, std::size_t owned_cells);

}  // namespace plexus::fluid

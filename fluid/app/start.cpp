// The fluid's start on each rank (start.hpp).
#include "start.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/io/checkpoint.hpp"

namespace fs = std::filesystem;

namespace plexus::fluid {

namespace {

// Values read from a file enter the fluid here: finite, or the start stops naming the file.
// `first`: the index of values[0] in the file's dataset.
void refuse_non_finite(const fs::path& file, const char* dataset, std::size_t first, std::span<const double> values) {
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k]))
      throw Error(file.string() + ": " + dataset + "[" + std::to_string(first + k) + "] = " + std::to_string(values[k]) +
                      " (not finite: the run had diverged, or the file was damaged)",
                  "restart from an earlier checkpoint");
}

// Rows of a rank file's states read at a time: 2^16 cells, 10-14 MiB.
constexpr std::size_t cells_a_piece = std::size_t(1) << 16;

struct RankFile {
  std::int64_t ranks = 0, steps_done = 0, step = 0;
};

// The attributes of one rank file, checked against the first's and the solver's.
RankFile read_attributes(const io::CheckpointReader& in, const fs::path& file, const FluidSolver& solver,
                         const RankFile* first) {
  RankFile f{in.int64_attribute("ranks"), in.int64_attribute("steps_done"), in.int64_attribute("step")};
  if (in.int64_attribute("fluid_cells") != static_cast<std::int64_t>(solver.fluid_cells()) || f.ranks < 1 ||
      (first && (f.ranks != first->ranks || f.steps_done != first->steps_done)))
    throw Error(file.string() + " belongs to another checkpoint or geometry (ranks, steps_done or fluid_cells differ from " +
                    rank_file(0) + "'s and the scene's)",
                "restart from a complete checkpoint of this scene");
  return f;
}

// One rank file's cells into the solver (those it owns), a piece at a time; returns how many it
// took. seen: per fluid cell, whether a file read so far listed it.
std::size_t restore_file(const io::CheckpointReader& in, const fs::path& file, FluidSolver& solver, std::size_t q,
                         std::vector<std::uint8_t>& seen) {
  const std::vector<std::size_t> shape = in.shape("cells");
  if (shape.size() != 1) throw Error(file.string() + ": 'cells' is not a list", "restart from an intact checkpoint");
  const std::vector<std::int64_t> cells = in.read_int64("cells", shape);
  for (std::int64_t k : cells) {
    if (k < 0 || k >= static_cast<std::int64_t>(seen.size()) || seen[static_cast<std::size_t>(k)])
      throw Error(file.string() + ": cell " + std::to_string(k) + " is outside the lattice or in two rank files",
                  "restart from an intact checkpoint");
    seen[static_cast<std::size_t>(k)] = 1;
  }
  std::vector<double> states;
  std::size_t taken = 0;
  for (std::size_t at = 0; at < cells.size(); at += cells_a_piece) {
    const std::size_t n = std::min(cells_a_piece, cells.size() - at);
    states.resize(n * q);
    in.read_float64_rows("states", {cells.size(), q}, at, states);
    refuse_non_finite(file, "states", at * q, states);
    taken += solver.restore_cells(std::span<const std::int64_t>(cells).subspan(at, n), states);
  }
  return taken;
}

Started load_rank_files(const fs::path& dir, FluidSolver& solver, int rank, int ranks, std::size_t owned_cells) {
  std::vector<std::uint32_t> slots;
  solver.state_slots(solver.fluid_slots().front(), slots);
  const std::size_t q = slots.size();
  const auto open = [&](std::int64_t r) {
    const fs::path file = dir / rank_file(static_cast<int>(r));
    if (!fs::exists(file))
      throw Error(file.string() + " is missing: the checkpoint's rank files are fluid_r0.h5 .. fluid_r<ranks - 1>.h5",
                  "restart from a complete checkpoint");
    return file;
  };
  const fs::path first_file = open(0);
  const RankFile first = read_attributes(io::CheckpointReader(first_file), first_file, solver, nullptr);
  solver.restore_rest(first.steps_done);
  Started s{first.steps_done, first.step};
  std::size_t taken = 0;
  std::vector<std::uint8_t> seen(solver.fluid_cells(), 0);
  if (first.ranks == ranks) {  // the same decomposition (a function of the geometry and rank count): the own file
    const fs::path file = open(rank);
    const io::CheckpointReader in(file);
    read_attributes(in, file, solver, &first);
    taken = restore_file(in, file, solver, q, seen);
    if (taken == owned_cells && in.shape("cells") == std::vector<std::size_t>{owned_cells}) return s;
    solver.restore_rest(first.steps_done);  // another decomposition: every file, as for another rank count
    taken = 0;
    std::fill(seen.begin(), seen.end(), 0);
  }
  for (std::int64_t r = 0; r < first.ranks; ++r) {
    const fs::path file = open(r);
    const io::CheckpointReader in(file);
    read_attributes(in, file, solver, &first);
    taken += restore_file(in, file, solver, q, seen);
  }
  if (taken != owned_cells)
    throw Error(dir.string() + ": the fluid rank files hold " + std::to_string(taken) + " states of the " +
                    std::to_string(owned_cells) + " fluid cells fluid rank " + std::to_string(rank) +
                    " owns (a cell missing, or in two rank files)",
                "restart from a complete checkpoint");
  return s;
}

Started load_whole_file(const fs::path& path, FluidSolver& solver) {
  const io::CheckpointReader in(path);
  const std::size_t n = solver.storage().stored_populations;
  Started s{in.int64_attribute("steps_done"), std::nullopt};
  solver.restore_pieces(s.steps_done, [&](std::size_t first, std::span<double> out) {
    in.read_float64_rows("populations", {n}, first, out);
    refuse_non_finite(path, "populations", first, out);
  });
  return s;
}

}  // namespace

void write_rank_file(const fs::path& file, std::span<const std::int64_t> cells, std::span<const double> states,
                     const FluidSolver& solver, int rank, int ranks, std::int64_t step) {
  io::CheckpointWriter w(file);
  const std::size_t q = cells.empty() ? 0 : states.size() / cells.size();
  w.write("cells", cells, {cells.size()});
  w.write("states", states, {cells.size(), q});
  w.set_attribute("steps_done", static_cast<std::int64_t>(solver.steps_done()));
  w.set_attribute("step", step);
  w.set_attribute("rank", static_cast<std::int64_t>(rank));
  w.set_attribute("ranks", static_cast<std::int64_t>(ranks));
  w.set_attribute("fluid_cells", static_cast<std::int64_t>(solver.fluid_cells()));
  w.commit();
}

Started load_start(const StartFrom& from, FluidSolver& solver, int rank, int ranks, std::size_t owned_cells) {
  switch (from.kind) {
    case StartFrom::rest: return {solver.steps_done(), std::nullopt};
    case StartFrom::whole_file: return load_whole_file(from.path, solver);
    case StartFrom::rank_files: return load_rank_files(from.path, solver, rank, ranks, owned_cells);
  }
  throw Error("fluid: unknown start " + std::to_string(static_cast<int>(from.kind)), "run the same plexus-fluid on every rank");
}

}  // namespace plexus::fluid

// Decomposition of the fluid bricks over MPI ranks (docs/fluid.md, "Running the fluid on several
// ranks"): a pure function of the bricks' positions and fluid-cell counts, no MPI in here.
//
// The bricks are ordered along a Morton (Z-order) curve over the cell coordinates of their first
// cell, and the curve is cut into `ranks` consecutive pieces holding nearly equal numbers of
// fluid cells (not of volume or bricks: a brick holds 1 to kernels::lanes fluid cells). Morton
// order keeps each piece compact, so the halo (the populations crossing a cut) grows like the
// surface of the pieces, not their volume; the brick axis enters with its cell coordinate, so a
// piece is about as long as it is wide in cells, not in bricks.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace plexus::fluid {

struct BrickWeight {
  std::array<int, 3> first_cell{0, 0, 0};  // lattice coordinates (x, y, z) of the brick's lane 0
  int fluid_cells = 0;                     // 1 .. kernels::lanes
};

struct Decomposition {
  int ranks = 1;
  std::vector<int> owner;                   // per brick (in the order given), 0 .. ranks - 1
  std::vector<std::size_t> cells_per_rank;  // fluid cells each rank owns
  // max over ranks of the fluid cells owned, over their mean, minus 1 (0: perfect balance).
  double imbalance() const;
};

// Every brick owned by exactly one rank; each rank's cells a consecutive piece of the Morton
// curve, cut where the running sum of fluid cells is nearest to k * total / ranks; no rank empty
// while there are at least `ranks` bricks. Refuses ranks < 1 (plexus::Error).
Decomposition decompose_bricks(std::span<const BrickWeight> bricks, int ranks);

// The Morton code of a lattice position (bits of x, y, z interleaved, x lowest), 21 bits each.
std::uint64_t morton_code(const std::array<int, 3>& p);

}  // namespace plexus::fluid

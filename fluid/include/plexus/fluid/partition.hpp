// Decomposition of the fluid bricks over MPI ranks (docs/fluid.md, "Running the fluid on several
// ranks"): a pure function of the bricks' positions and fluid-cell counts, no MPI in here.
//
// The bricks are ordered along a curve and the curve is cut into `ranks` consecutive pieces
// holding nearly equal numbers of fluid cells (not of volume or bricks: a brick holds 1 to
// kernels::lanes fluid cells). Two curves:
//   Curve::cells: a Morton (Z-order) curve over the cell coordinates of each brick's first cell,
//     so that a piece is about as long as it is wide in cells;
//   Curve::rows: a Morton curve over the rows of bricks (the two coordinates other than the brick
//     axis), each row's bricks in storage order, so that a piece is a bundle of whole rows.
// Morton order keeps each piece compact, so the halo (the populations crossing a cut) grows like
// the surface of the pieces, not their volume. Which curve has the smaller halo depends on the
// geometry: zebrafish_case1 on 2 ranks 37.9 KiB per step (cells) against 273.7 KiB (rows: its
// rows run along the vessel); the 128^3 pillar box 2930 against 744 KiB (cells cuts it across its
// pillars' rows of bricks). decompose() in solver.hpp takes the one with the smaller halo.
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

enum class Curve { cells, rows };

struct Decomposition {
  int ranks = 1;
  std::vector<int> owner;                   // per brick (in the order given), 0 .. ranks - 1
  std::vector<std::size_t> cells_per_rank;  // fluid cells each rank owns
  Curve curve = Curve::cells;
  // max over ranks of the fluid cells owned, over their mean, minus 1 (0: perfect balance).
  double imbalance() const;
};

// Every brick owned by exactly one rank; each rank's cells a consecutive piece of the curve, cut
// where the running sum of fluid cells is nearest to k * total / ranks; no rank empty while
// there are at least `ranks` bricks. brick_axis: 0, 1, 2 (StorageReport::brick_axis). Refuses
// ranks < 1 and coordinates outside 0 .. 2^21 - 1 (plexus::Error).
Decomposition decompose_bricks(std::span<const BrickWeight> bricks, int ranks, int brick_axis, Curve curve);

// The position of a brick on Curve::rows: the Morton code of its row (the coordinates along
// brick_axis + 1 and + 2, interleaved, the first lowest), then its coordinate along the axis.
std::uint64_t curve_key(const std::array<int, 3>& first_cell, int brick_axis);
// The position on Curve::cells: the Morton code of the cell (x, y, z interleaved, x lowest).
std::uint64_t morton_code(const std::array<int, 3>& p);

}  // namespace plexus::fluid

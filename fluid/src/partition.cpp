// Decomposition of the fluid bricks over ranks: a Morton curve cut by fluid cells (partition.hpp).
#include "plexus/fluid/partition.hpp"

#include <algorithm>
#include <numeric>

#include "plexus/common/error.hpp"

namespace plexus::fluid {

namespace {

// The bits of v (21 of them) spread to every third bit.
std::uint64_t spread_bits3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

// The bits of v (21 of them) spread to every second bit.
std::uint64_t spread_bits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 16) & 0x0000ffff0000ffffULL;
  v = (v | v << 8) & 0x00ff00ff00ff00ffULL;
  v = (v | v << 4) & 0x0f0f0f0f0f0f0f0fULL;
  v = (v | v << 2) & 0x3333333333333333ULL;
  v = (v | v << 1) & 0x5555555555555555ULL;
  return v;
}

}  // namespace

std::uint64_t morton_code(const std::array<int, 3>& p) {
  return spread_bits3(static_cast<std::uint64_t>(p[0])) | spread_bits3(static_cast<std::uint64_t>(p[1])) << 1 |
         spread_bits3(static_cast<std::uint64_t>(p[2])) << 2;
}

std::uint64_t curve_key(const std::array<int, 3>& p, int axis) {
  const auto at = [&](int a) { return static_cast<std::uint64_t>(p[(axis + a) % 3]); };
  return (spread_bits(at(1)) | spread_bits(at(2)) << 1) << 21 | at(0);
}

double Decomposition::imbalance() const {
  if (cells_per_rank.empty()) return 0;
  const double total = static_cast<double>(std::accumulate(cells_per_rank.begin(), cells_per_rank.end(), std::size_t(0)));
  if (total == 0) return 0;
  const double most = static_cast<double>(*std::max_element(cells_per_rank.begin(), cells_per_rank.end()));
  return most / (total / static_cast<double>(cells_per_rank.size())) - 1;
}

Decomposition decompose_bricks(std::span<const BrickWeight> bricks, int ranks, int brick_axis, Curve curve) {
  if (ranks < 1)
    throw Error("fluid decomposition: " + std::to_string(ranks) + " ranks", "run the fluid on at least 1 rank");
  if (brick_axis < 0 || brick_axis > 2)
    throw Error("fluid decomposition: brick axis " + std::to_string(brick_axis), "give 0, 1 or 2 (StorageReport::brick_axis)");
  Decomposition d;
  d.ranks = ranks;
  d.curve = curve;
  d.owner.assign(bricks.size(), 0);
  d.cells_per_rank.assign(static_cast<std::size_t>(ranks), 0);
  std::vector<std::size_t> order(bricks.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::vector<std::uint64_t> code(bricks.size());
  for (std::size_t b = 0; b < bricks.size(); ++b) {
    for (int a = 0; a < 3; ++a)
      if (bricks[b].first_cell[a] < 0 || bricks[b].first_cell[a] >= (1 << 21))
        throw Error("fluid decomposition: brick at coordinate " + std::to_string(bricks[b].first_cell[a]) +
                        " outside 0 .. 2^21 - 1",
                    "a box this large is beyond the curve keys of partition.cpp");
    code[b] = curve == Curve::rows ? curve_key(bricks[b].first_cell, brick_axis) : morton_code(bricks[b].first_cell);
  }
  // Ties (never for distinct bricks) broken by the given order, so the result is deterministic.
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return code[a] < code[b]; });
  std::size_t total = 0;
  for (const BrickWeight& b : bricks) total += static_cast<std::size_t>(b.fluid_cells);
  // Brick k of the curve goes to the rank whose share [r total / ranks, (r + 1) total / ranks)
  // holds the middle of the brick's cells: each cut falls at the brick boundary nearest its ideal
  // place. Then no rank is left empty while there are bricks to spare.
  std::size_t before = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t b = order[k];
    const auto cells = static_cast<std::size_t>(bricks[b].fluid_cells);
    const std::size_t middle2 = 2 * before + cells;  // twice the position of the brick's middle
    int r = total == 0 ? 0 : static_cast<int>(middle2 * static_cast<std::size_t>(ranks) / (2 * total));
    r = std::min(r, ranks - 1);
    d.owner[b] = r;
    before += cells;
  }
  if (static_cast<int>(order.size()) >= ranks) {
    // A rank left empty by very uneven bricks takes the first brick of the next piece (or the
    // last of the previous one); rare, and it keeps the pieces consecutive.
    for (int pass = 0; pass < ranks; ++pass) {
      std::vector<std::size_t> first(static_cast<std::size_t>(ranks), order.size()), count(static_cast<std::size_t>(ranks), 0);
      for (std::size_t k = 0; k < order.size(); ++k) {
        const int r = d.owner[order[k]];
        if (first[r] == order.size()) first[r] = k;
        ++count[r];
      }
      bool moved = false;
      for (int r = 0; r < ranks && !moved; ++r) {
        if (count[r] != 0) continue;
        // The curve position where rank r's piece belongs: after the last brick of a lower rank.
        std::size_t k = 0;
        while (k < order.size() && d.owner[order[k]] < r) ++k;
        if (k < order.size() && count[d.owner[order[k]]] > 1) {
          d.owner[order[k]] = r;
          moved = true;
        } else if (k > 0 && count[d.owner[order[k - 1]]] > 1) {
          d.owner[order[k - 1]] = r;
          moved = true;
        }
      }
      if (!moved) break;
    }
  }
  for (std::size_t b = 0; b < bricks.size(); ++b)
    d.cells_per_rank[d.owner[b]] += static_cast<std::size_t>(bricks[b].fluid_cells);
  return d;
}

}  // namespace plexus::fluid

// Helpers of the optical-tweezers tests (test_tweezers.cpp, test_tweezers_long.cpp): a human red
// blood cell stretched at rows of Mills et al. 2004, and the check against their range.
#pragma once
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/topology.hpp"
#include "plexus/membrane/tweezers.hpp"

namespace plexus::membrane::test {

// The membrane of `mesh` with the human parameter set (human_rbc_moduli()).
inline Membrane human_rbc(const Mesh& mesh) { return make_membrane(mesh, build_topology(mesh), human_rbc_moduli()); }

// A cell after stretch_cell: its membrane, last equilibrium and the point of each force.
struct StretchedCell {
  Membrane membrane;
  Positions shape;
  std::vector<TweezersPoint> curve;
};

// The human cell evans_fung_rbc(subdivisions) stretched at the forces of mills_2004()[rows[k]]
// in turn; curve[k] belongs to row rows[k].
inline StretchedCell stretch_human_rbc(int subdivisions, const std::vector<int>& rows) {
  const Mesh mesh = evans_fung_rbc(subdivisions);
  StretchedCell cell{human_rbc(mesh), mesh.vertices, {}};
  std::vector<double> forces;
  for (int i : rows) forces.push_back(mills_2004()[i].force);
  cell.curve = stretch_cell(cell.membrane, cell.shape, forces);
  return cell;
}

// Every row of mills_2004(), in order.
inline std::vector<int> all_mills_rows() {
  std::vector<int> rows(mills_2004().size());
  std::iota(rows.begin(), rows.end(), 0);
  return rows;
}

// Both diameters of `p` inside the experimental lo-hi range of `m`.
inline void expect_inside_mills_range(const TweezersPoint& p, const TweezersMeasurement& m) {
  EXPECT_GT(p.axial_diameter, m.axial_lo) << "F = " << m.force;
  EXPECT_LT(p.axial_diameter, m.axial_hi) << "F = " << m.force;
  EXPECT_GT(p.transverse_diameter, m.transverse_lo) << "F = " << m.force;
  EXPECT_LT(p.transverse_diameter, m.transverse_hi) << "F = " << m.force;
}

}  // namespace plexus::membrane::test

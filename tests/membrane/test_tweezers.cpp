// Reduced optical-tweezers validation for the default run: a 642-node Evans-Fung cell at four of
// the forces of Mills et al. 2004 (the full curve on 2562 nodes is test_tweezers_long.cpp).
//
// Tolerances: the experimental lo-hi range of each diameter, as in the full test. On this mesh
// the diameters lie within 1.5 % of the 2562-node values and 1.9 % of the 10242-node values
// (docs/membrane.md), smaller than the distance of every simulated diameter from the edges of
// the range except the transverse one at 108.9 pN, which is 2.1 % inside on this mesh and 0.9 %
// on the fine one; that force is therefore left to the long test.
#include <vector>

#include <gtest/gtest.h>

#include "plexus/common/error.hpp"
#include "tweezers_support.hpp"

namespace plexus::membrane {
namespace {

TEST(OpticalTweezers, CoarseCellInsideTheMillsRange) {
  const std::vector<int> used{0, 2, 4, 9};  // 0, 30.754, 67.964, 192.688 pN
  const test::StretchedCell cell = test::stretch_human_rbc(3, used);
  const std::vector<TweezersPoint>& curve = cell.curve;
  for (std::size_t k = 0; k < used.size(); ++k) {
    const TweezersMeasurement& m = mills_2004()[used[k]];
    const TweezersPoint& p = curve[k];
    ASSERT_TRUE(p.relaxation.converged) << "F = " << m.force << " N";
    test::expect_inside_mills_range(p, m);
    if (k > 0) {
      EXPECT_GT(p.axial_diameter, curve[k - 1].axial_diameter);
      EXPECT_LT(p.transverse_diameter, curve[k - 1].transverse_diameter);
    }
  }
  // The volume penalty holds the enclosed volume (the cytosol is incompressible) to 1 %.
  EXPECT_NEAR(enclosed_volume(cell.membrane, cell.shape) / cell.membrane.reference.volume, 1, 1e-2);
}

TEST(OpticalTweezers, BadLoadsAreRefused) {
  const Mesh mesh = evans_fung_rbc(2);
  const Membrane membrane = test::human_rbc(mesh);
  Positions shape = mesh.vertices;
  EXPECT_THROW(stretch_cell(membrane, shape, {-1e-12}), Error);
  TweezersOptions bad;
  bad.end_fraction = 0.6;
  EXPECT_THROW(stretch_cell(membrane, shape, {1e-12}, bad), Error);
}

}  // namespace
}  // namespace plexus::membrane

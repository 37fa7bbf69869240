// The full optical-tweezers curve of Mills et al. 2004 on a 2562-node Evans-Fung cell (LABEL long).
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "tweezers_support.hpp"

namespace plexus::membrane {
namespace {

TEST(OpticalTweezers, MillsCurveWithTheHumanParameterSet) {
  const std::vector<TweezersPoint> curve = test::stretch_human_rbc(4, test::all_mills_rows()).curve;

  std::printf("| F (pN) | D_A (um) | Mills D_A mean | error | D_T (um) | Mills D_T mean | error | iterations |\n");
  for (std::size_t i = 0; i < curve.size(); ++i) {
    const TweezersMeasurement& m = mills_2004()[i];
    const TweezersPoint& p = curve[i];
    ASSERT_TRUE(p.relaxation.converged) << "F = " << m.force << " N, residual " << p.relaxation.residual;
    std::printf("| %.3f | %.3f | %.3f | %+.1f %% | %.3f | %.3f | %+.1f %% | %d |\n", m.force * 1e12,
                p.axial_diameter * 1e6, m.axial_mean * 1e6, 100 * (p.axial_diameter / m.axial_mean - 1),
                p.transverse_diameter * 1e6, m.transverse_mean * 1e6,
                100 * (p.transverse_diameter / m.transverse_mean - 1), p.relaxation.iterations);
    test::expect_inside_mills_range(p, m);
  }
}

}  // namespace
}  // namespace plexus::membrane

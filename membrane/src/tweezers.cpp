#include "plexus/membrane/tweezers.hpp"

#include <algorithm>
#include <numeric>
#include <string>

#include "plexus/common/error.hpp"

namespace plexus::membrane {

const std::array<TweezersMeasurement, 10>& mills_2004() {
  constexpr double pN = 1e-12, um = 1e-6;
  static const std::array<TweezersMeasurement, 10> table = [] {
    const double rows[10][7] = {
        {0, 7.740, 7.113, 8.355, 7.738, 7.160, 8.492},
        {15.987, 6.707, 5.942, 7.451, 9.155, 8.344, 9.995},
        {30.754, 6.107, 5.321, 6.836, 10.029, 8.905, 11.160},
        {47.245, 5.399, 4.488, 6.472, 11.341, 10.063, 12.753},
        {67.964, 4.963, 3.874, 6.067, 12.322, 10.898, 13.796},
        {87.837, 4.747, 3.603, 5.864, 13.027, 11.436, 14.682},
        {108.949, 4.475, 3.395, 5.578, 13.626, 11.783, 15.512},
        {130.513, 4.529, 3.448, 5.511, 14.062, 12.144, 16.056},
        {150.809, 4.475, 3.457, 5.450, 14.553, 12.426, 16.730},
        {192.688, 4.257, 3.440, 5.091, 15.261, 12.954, 17.650},
    };
    std::array<TweezersMeasurement, 10> t{};
    for (int i = 0; i < 10; ++i) {
      const double* r = rows[i];
      t[i] = {r[0] * pN, r[1] * um, r[2] * um, r[3] * um, r[4] * um, r[5] * um, r[6] * um};
    }
    return t;
  }();
  return table;
}

std::vector<TweezersPoint> stretch_cell(const Membrane& membrane, Positions& shape, const std::vector<double>& forces,
                                        const TweezersOptions& options) {
  const int n = membrane.reference.vertex_count;
  if (shape.cols() != n) {
    throw Error("tweezers: the shape has " + std::to_string(shape.cols()) + " nodes, the membrane " +
                    std::to_string(n),
                "pass the membrane's reference positions as the starting shape");
  }
  if (!(options.end_fraction > 0 && options.end_fraction < 0.5)) {
    throw Error("tweezers: end_fraction = " + std::to_string(options.end_fraction) + " is outside (0, 0.5)",
                "spread the force over a small end cap of the cell, e.g. end_fraction = 0.02 (2 % of the nodes)");
  }
  // The end caps, chosen once on the starting shape: the nodes of smallest and largest x.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return shape(0, a) < shape(0, b); });
  const int cap = std::max(1, static_cast<int>(options.end_fraction * n + 0.5));

  std::vector<TweezersPoint> curve;
  Positions loads = Positions::Zero(3, n);
  for (double force : forces) {
    if (!(force >= 0)) {
      throw Error("tweezers: stretching force " + std::to_string(force) + " N is negative or not a number",
                  "give the force on each bead as a value >= 0 in N (it pulls the two ends apart)");
    }
    for (int k = 0; k < cap; ++k) {
      loads(0, order[k]) = -force / cap;
      loads(0, order[n - 1 - k]) = force / cap;
    }
    TweezersPoint point;
    point.force = force;
    point.relaxation = relax(membrane, loads, shape, options.relaxation);
    point.axial_diameter = shape.row(0).maxCoeff() - shape.row(0).minCoeff();
    point.transverse_diameter = shape.row(1).maxCoeff() - shape.row(1).minCoeff();
    curve.push_back(point);
  }
  return curve;
}

}  // namespace plexus::membrane

// The bench boxes of plexus-bench-lbm and plexus-bench-lbm-ranks (docs/fluid.md): a dense
// periodic cube, and the same cube with pillars between y walls.
#pragma once
#include <cmath>
#include <cstddef>

#include "plexus/fluid/solver.hpp"

namespace plexus::bench {

inline fluid::Geometry dense_box(int n) {
  fluid::Geometry g;
  g.nx = g.ny = g.nz = n;
  g.solid.assign(std::size_t(n) * n * n, 0);
  for (auto& f : g.faces) f.kind = fluid::BoundaryKind::Periodic;
  return g;
}

// Pillars (cylinders along z) on a staggered grid between y walls, like the plexus's
// intussusceptive pillars: about 35 % of the cells solid.
inline fluid::Geometry pillar_box(int n) {
  fluid::Geometry g = dense_box(n);
  g.face(fluid::Face::YMin).kind = g.face(fluid::Face::YMax).kind = fluid::BoundaryKind::Wall;
  const double spacing = n / 4.0, radius = 0.33 * spacing;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        for (int i = 0; i < 5; ++i)
          for (int j = 0; j < 5; ++j) {
            const double cx = i * spacing + (j % 2) * spacing / 2, cy = j * spacing;
            if (std::hypot(x - cx, y - cy) < radius) g.solid[g.index(x, y, z)] = 1;
          }
  return g;
}

}  // namespace plexus::bench

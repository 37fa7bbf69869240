#include "example_run.hpp"

#include <plexus/io/run_index.hpp>

namespace plexus::io::test::example {

UniformGrid example_grid() { return {{nx, ny, nz}, dx, origin}; }

FluidFields fluid_fields(std::int64_t step) {
  FluidFields f;
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) {
        const std::array<std::size_t, 3> ijk{i, j, k};
        for (int c = 0; c < 3; ++c) f.velocity.push_back(rate * (origin[c] + dx * double(ijk[c])));
        f.pressure.push_back(1.0 + double(i) + 10.0 * double(j) + 100.0 * double(k) + double(step));
        f.solid.push_back(j == 0 ? 1 : 0);
      }
  return f;
}

Tetrahedron tetrahedron(std::int64_t id, std::int64_t step) {
  const double corners[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const double shift[3] = {5e-6 * double(id), 1e-9 * double(step), 0};
  Tetrahedron t;
  double centroid[3] = {0, 0, 0};
  for (const auto& corner : corners)
    for (int c = 0; c < 3; ++c) {
      t.positions.push_back(1e-6 * corner[c] + shift[c]);
      centroid[c] += t.positions.back() / 4;
    }
  for (std::size_t n = 0; n < 4; ++n)
    for (std::size_t c = 0; c < 3; ++c) t.forces.push_back(-stiffness * (t.positions[3 * n + c] - centroid[c]));
  return t;
}

void write_fluid_snapshot(FluidSeriesWriter& writer, std::size_t s) {
  const FluidFields f = fluid_fields(steps[s]);
  const std::vector<NodeField> fields{{"velocity", "m/s", 3, std::span<const double>(f.velocity)},
                                      {"pressure", "Pa", 1, std::span<const double>(f.pressure)},
                                      {"solid", "1", 1, std::span<const std::uint8_t>(f.solid)}};
  writer.write(steps[s], times[s], fields);
}

void write_cell_snapshot(CellSeriesWriter& writer, std::size_t s) {
  std::vector<Tetrahedron> shapes;
  for (std::int64_t id : cell_ids) shapes.push_back(tetrahedron(id, steps[s]));
  std::vector<CellSurface> cells;
  for (std::size_t c = 0; c < shapes.size(); ++c) {
    cells.push_back({cell_ids[c], shapes[c].positions, shapes[c].triangles,
                     {{"force", "N", 3, std::span<const double>(shapes[c].forces)}}});
  }
  writer.write(steps[s], times[s], cells);
}

void write_example_run(const std::filesystem::path& dir) {
  FluidSeriesWriter fluid(dir, example_grid());
  CellSeriesWriter cells(dir);
  write_run_index(dir, {"fluid.xdmf", "cells.xdmf"});
  for (std::size_t s = 0; s < steps.size(); ++s) {
    write_fluid_snapshot(fluid, s);
    write_cell_snapshot(cells, s);
  }
}

}  // namespace plexus::io::test::example

// The example run the io tests write: analytic fluid fields on a 4 x 3 x 2 grid and two
// tetrahedral cells at two output times. check_output.py and open_in_paraview.py expect exactly
// these values.
#pragma once
#include <plexus/io/cell_output.hpp>
#include <plexus/io/fluid_output.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace plexus::io::test::example {

constexpr std::size_t nx = 4, ny = 3, nz = 2;
constexpr double dx = 0.5e-6;                                // m
constexpr std::array<double, 3> origin{1e-6, -2e-6, 3e-6};  // m
constexpr double rate = 1e3;                                 // velocity = rate * position [1/s]
constexpr double stiffness = 1e-6;                           // force = -stiffness (x - centroid) [N/m]
constexpr std::array<double, 2> times{0.0, 1e-4};            // s
constexpr std::array<std::int64_t, 2> steps{0, 10};
constexpr std::array<std::int64_t, 2> cell_ids{3, 7};

UniformGrid example_grid();

struct FluidFields {
  std::vector<double> velocity, pressure;
  std::vector<std::uint8_t> solid;
};
// velocity = rate * x, pressure = 1 + i + 10 j + 100 k + step [Pa], solid where j == 0; x fastest.
FluidFields fluid_fields(std::int64_t step);

// A unit tetrahedron scaled to 1 um with outward-oriented triangles, shifted by 5 um * id along x
// and 1 nm * step along y; force = -stiffness (x - centroid).
struct Tetrahedron {
  std::vector<double> positions, forces;
  std::vector<std::int32_t> triangles{0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
};
Tetrahedron tetrahedron(std::int64_t id, std::int64_t step);

// Snapshot s (0 or 1) of each series.
void write_fluid_snapshot(FluidSeriesWriter& writer, std::size_t s);
void write_cell_snapshot(CellSeriesWriter& writer, std::size_t s);
// Both series and run.xdmf in `dir`.
void write_example_run(const std::filesystem::path& dir);

}  // namespace plexus::io::test::example

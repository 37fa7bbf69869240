// Fluid and cell snapshot series: HDF5 contents read back with the HDF5 C API, the XDMF indices
// parsed as XML and the files opened with h5py by check_output.py, crash consistency, errors.
#include "error_message.hpp"
#include "example_run.hpp"
#include "io_test_support.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/cell_output.hpp>
#include <plexus/io/fluid_output.hpp>

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

namespace plexus::io {
namespace {

namespace fs = std::filesystem;
using namespace test::example;
using test::error_message;
using test::scratch_directory;

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(FluidSeries, SnapshotHoldsFieldsSlowestIndexFirstWithUnitsAndGridAttributes) {
  const fs::path dir = scratch_directory();
  write_example_run(dir);
  const fs::path file = dir / "fluid_00000010.h5";

  const test::Array velocity = test::read_array(file, "/velocity");
  EXPECT_EQ(velocity.dims, (std::vector<hsize_t>{nz, ny, nx, 3}));
  EXPECT_EQ(velocity.type_class, H5T_FLOAT);
  EXPECT_EQ(velocity.type_size, 8u);
  // Node (i, j, k) = (3, 1, 1): x = (2.5, -1.5, 3.5) um, velocity = rate * x.
  const std::size_t n = 3 + nx * (1 + ny * 1);
  EXPECT_DOUBLE_EQ(velocity.values[3 * n + 0], rate * 2.5e-6);
  EXPECT_DOUBLE_EQ(velocity.values[3 * n + 1], rate * -1.5e-6);
  EXPECT_DOUBLE_EQ(velocity.values[3 * n + 2], rate * 3.5e-6);

  const test::Array pressure = test::read_array(file, "/pressure");
  EXPECT_EQ(pressure.dims, (std::vector<hsize_t>{nz, ny, nx}));
  EXPECT_EQ(pressure.values[n], 1.0 + 3 + 10 * 1 + 100 * 1 + 10);
  const test::Array solid = test::read_array(file, "/solid");
  EXPECT_EQ(solid.type_class, H5T_INTEGER);
  EXPECT_EQ(solid.type_size, 1u);
  EXPECT_EQ(solid.values[0 + nx * (0 + ny * 1)], 1.0);
  EXPECT_EQ(solid.values[n], 0.0);

  EXPECT_EQ(test::read_string_attribute(file, "/velocity", "unit"), "m/s");
  EXPECT_EQ(test::read_string_attribute(file, "/pressure", "unit"), "Pa");
  EXPECT_EQ(test::read_int64_attribute(file, "/", "step"), 10);
  EXPECT_EQ(test::read_double_attribute(file, "/", "time"), 1e-4);
  EXPECT_EQ(test::read_string_attribute(file, "/", "time_unit"), "s");
  EXPECT_EQ(test::read_double_attribute(file, "/", "dx"), dx);
  EXPECT_EQ(test::read_string_attribute(file, "/", "dx_unit"), "m");
  EXPECT_EQ(test::read_double_array_attribute(file, "/", "origin"), (std::vector<double>(origin.begin(), origin.end())));
  EXPECT_EQ(test::read_double_array_attribute(file, "/", "nodes"), (std::vector<double>{nx, ny, nz}));
}

TEST(FluidSeries, Float32PrecisionStoresSinglePrecisionAndSaysSoInTheIndex) {
  const fs::path dir = scratch_directory();
  FluidSeriesWriter writer(dir, example_grid(), Precision::float32);
  const FluidFields f = fluid_fields(0);
  const std::vector<NodeField> fields{{"velocity", "m/s", 3, std::span<const double>(f.velocity)}};
  writer.write(0, 0.0, fields);
  const test::Array velocity = test::read_array(dir / "fluid_00000000.h5", "/velocity");
  EXPECT_EQ(velocity.type_size, 4u);
  for (std::size_t v = 0; v < f.velocity.size(); ++v) {
    EXPECT_EQ(velocity.values[v], double(float(f.velocity[v])));
  }
  EXPECT_NE(read_text(writer.index_path()).find("NumberType=\"Float\" Precision=\"4\""), std::string::npos);
}

TEST(CellSeries, SnapshotHoldsEachCellsSurfaceAndNodeForces) {
  const fs::path dir = scratch_directory();
  write_example_run(dir);
  const fs::path file = dir / "cells_00000010.h5";
  EXPECT_EQ(test::read_int64_attribute(file, "/", "cell_count"), 2);
  EXPECT_EQ(test::read_int64_attribute(file, "/cell_7", "id"), 7);
  const test::Array x = test::read_array(file, "/cell_7/positions");
  EXPECT_EQ(x.dims, (std::vector<hsize_t>{4, 3}));
  // Node 1 of cell 7 at step 10: (1 um + 35 um, 10 nm, 0).
  EXPECT_DOUBLE_EQ(x.values[3], 1e-6 + 35e-6);
  EXPECT_DOUBLE_EQ(x.values[4], 1e-8);
  const test::Array triangles = test::read_array(file, "/cell_7/triangles");
  EXPECT_EQ(triangles.dims, (std::vector<hsize_t>{4, 3}));
  EXPECT_EQ(triangles.type_class, H5T_INTEGER);
  EXPECT_EQ(triangles.type_size, 4u);
  EXPECT_EQ(triangles.values, (std::vector<double>{0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
  const test::Array force = test::read_array(file, "/cell_7/force");
  EXPECT_EQ(force.dims, (std::vector<hsize_t>{4, 3}));
  // Node 0 sits at the centroid minus (0.25, 0.25, 0.25) um: force = +stiffness * 0.25 um, up to
  // the rounding of subtracting the 35 um offset (~1e-14 relative).
  EXPECT_NEAR(force.values[0], stiffness * 0.25e-6, 1e-12 * stiffness * 0.25e-6);
  EXPECT_EQ(test::read_string_attribute(file, "/cell_7/force", "unit"), "N");
  EXPECT_EQ(test::read_string_attribute(file, "/cell_7/positions", "unit"), "m");
}

TEST(Xdmf, IndicesParseAsXmlWithZyxOrderTimesAndDatasetPaths) {
  const fs::path dir = scratch_directory();
  write_example_run(dir);
  const test::Command check = test::check_output("xdmf", dir);
  EXPECT_EQ(check.exit_code, 0) << check.output;
}

TEST(Xdmf, H5pyOpensEveryIndexedDatasetWithTheIndexedShapeAndValues) {
  const fs::path dir = scratch_directory();
  write_example_run(dir);
  const test::Command check = test::check_output("h5py", dir);
  if (check.exit_code == 77) GTEST_SKIP() << "h5py is not importable by /usr/bin/python3: " << check.output;
  EXPECT_EQ(check.exit_code, 0) << check.output;
}

TEST(Xdmf, IndexIsCompleteAfterEverySnapshotEvenWhenTheProcessIsKilled) {
  const fs::path dir = scratch_directory();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // No destructor, no flush at exit: whatever the index says must already be on disk.
    FluidSeriesWriter writer(dir, example_grid());
    for (std::size_t s = 0; s < steps.size(); ++s) write_fluid_snapshot(writer, s);
    std::ofstream(dir / "fluid_00000020.h5.tmp") << "half a snapshot";  // killed while writing step 20
    std::ofstream(dir / "fluid.xdmf.tmp") << "<Xdmf><Domain><Grid";    // ... and its index
    ::kill(::getpid(), SIGKILL);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

  const test::Command check = test::check_output("consistent", dir);
  EXPECT_EQ(check.exit_code, 0) << check.output;
  EXPECT_NE(check.output.find("fluid 2\n"), std::string::npos) << check.output;
  EXPECT_EQ(test::read_array(dir / "fluid_00000010.h5", "/pressure").values[0], 1.0 + 10);
}

TEST(Resume, IndexRebuiltFromTheFilesEqualsTheIndexAsWritten) {
  const fs::path dir = scratch_directory();
  write_example_run(dir);
  const std::string fluid_index = read_text(dir / "fluid.xdmf");
  const std::string cells_index = read_text(dir / "cells.xdmf");
  std::ofstream(dir / "fluid_00000020.h5.tmp") << "left by a crash";

  // Restart from a checkpoint at step 10: both snapshots stay, the index is the same text.
  FluidSeriesWriter::resume(dir, example_grid(), Precision::float64, 10);
  CellSeriesWriter::resume(dir, Precision::float64, 10);
  EXPECT_EQ(read_text(dir / "fluid.xdmf"), fluid_index);
  EXPECT_EQ(read_text(dir / "cells.xdmf"), cells_index);

  // Restart from step 5: step 10 drops out of the index, and writing it again restores the series.
  FluidSeriesWriter fluid = FluidSeriesWriter::resume(dir, example_grid(), Precision::float64, 5);
  CellSeriesWriter cells = CellSeriesWriter::resume(dir, Precision::float64, 5);
  const test::Command after_restart = test::check_output("consistent", dir);
  EXPECT_NE(after_restart.output.find("cells 1\nfluid 1\n"), std::string::npos) << after_restart.output;
  write_fluid_snapshot(fluid, 1);
  write_cell_snapshot(cells, 1);
  EXPECT_EQ(read_text(dir / "fluid.xdmf"), fluid_index);
  EXPECT_EQ(read_text(dir / "cells.xdmf"), cells_index);
}

TEST(Resume, RunDirectoryOfAnotherGridIsRefused) {
  const fs::path dir = scratch_directory();
  write_example_run(dir);
  UniformGrid finer = example_grid();
  finer.dx /= 2;
  try {
    FluidSeriesWriter::resume(dir, finer, Precision::float64, 10);
    ADD_FAILURE() << "resumed a series of another grid";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fluid_00000000.h5 in " + dir.string() + " holds another grid"),
              std::string::npos) << e.what();
  }
}

TEST(FluidSeries, OnlyTheFieldsPassedAreWritten) {
  const fs::path dir = scratch_directory();
  FluidSeriesWriter writer(dir, example_grid());
  const FluidFields f = fluid_fields(0);
  const std::vector<NodeField> fields{{"pressure", "Pa", 1, std::span<const double>(f.pressure)}};
  writer.write(0, 0.0, fields);
  const std::string index = read_text(writer.index_path());
  EXPECT_NE(index.find("fluid_00000000.h5:/pressure"), std::string::npos);
  EXPECT_EQ(index.find("velocity"), std::string::npos);
  EXPECT_THROW(test::read_array(dir / "fluid_00000000.h5", "/velocity"), std::runtime_error);
}

TEST(OutputErrors, UnwritableDirectoryIsRefusedNamingItAndTheReason) {
  // /proc exists but refuses new files, even to root (permission bits would not stop root).
  const std::string proc = error_message([] { FluidSeriesWriter("/proc", example_grid()); });
  EXPECT_NE(proc.find("output directory /proc is not writable"), std::string::npos) << proc;
  EXPECT_NE(proc.find("fix: choose another output directory"), std::string::npos) << proc;

  const fs::path dir = scratch_directory();
  std::ofstream(dir / "a_file") << "x";
  const std::string under_file = error_message([&] { CellSeriesWriter(dir / "a_file" / "run"); });
  EXPECT_NE(under_file.find("cannot create output directory"), std::string::npos) << under_file;
  EXPECT_NE(under_file.find("Not a directory"), std::string::npos) << under_file;
}

TEST(OutputErrors, BadSnapshotsAreRefusedWithCauseAndFix) {
  const fs::path dir = scratch_directory();
  FluidSeriesWriter fluid(dir, example_grid());
  const std::vector<double> short_field(nx * ny * nz * 3 - 1, 0.0);
  const std::vector<NodeField> wrong_size{{"velocity", "m/s", 3, std::span<const double>(short_field)}};
  const std::string size = error_message([&] { fluid.write(0, 0.0, wrong_size); });
  EXPECT_NE(size.find("holds 71 values, expected 72 (24 nodes x 3 components)"), std::string::npos) << size;

  const FluidFields f = fluid_fields(0);
  const std::vector<NodeField> fields{{"pressure", "Pa", 1, std::span<const double>(f.pressure)}};
  fluid.write(5, 1.0, fields);
  const std::string order = error_message([&] { fluid.write(5, 2.0, fields); });
  EXPECT_NE(order.find("does not follow step 5"), std::string::npos) << order;

  CellSeriesWriter cells(dir);
  Tetrahedron t = tetrahedron(0, 0);
  t.triangles[4] = 4;
  const std::vector<CellSurface> broken{{0, t.positions, t.triangles, {}}};
  const std::string index = error_message([&] { cells.write(0, 0.0, broken); });
  EXPECT_NE(index.find("triangle 1 refers to node 4 of 4"), std::string::npos) << index;
  EXPECT_FALSE(fs::exists(dir / "cells_00000000.h5"));
}

}  // namespace
}  // namespace plexus::io

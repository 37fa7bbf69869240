// The shipped membrane-only scene configs/tweezers_human_rbc.toml, run through `plexus run`
// (coupler + plexus-membrane): at every force of Mills et al. 2004 the axial and transverse
// diameters lie inside the experimental range (validation-data.md section 3), with one parameter
// set for the whole curve. The error against the mean is printed per force.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "plexus/membrane/tweezers.hpp"

namespace fs = std::filesystem;

TEST(TweezersScene, DiametersInsideTheMillsRangeAtEveryForce) {
  const fs::path out = fs::temp_directory_path() / ("plexus-tweezers-" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string cmd = std::string(PLEXUS_BINARY_DIR) + "/bin/plexus run " + PLEXUS_SOURCE_DIR +
                          "/configs/tweezers_human_rbc.toml --out " + out.string() + " > " + out.string() + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "see " << out << ".log";
  std::ifstream csv(out / "tweezers_0.csv");
  std::string line;
  std::getline(csv, line);
  ASSERT_EQ(line, "force [N],axial_diameter [m],transverse_diameter [m],residual [1]");
  const auto& mills = plexus::membrane::mills_2004();
  std::size_t row = 0;
  while (std::getline(csv, line)) {
    ASSERT_LT(row, mills.size());
    double f, axial, transverse, residual;
    char comma;
    std::istringstream in(line);
    in >> f >> comma >> axial >> comma >> transverse >> comma >> residual;
    const auto& m = mills[row];
    EXPECT_NEAR(f, m.force, 1e-15);
    EXPECT_LT(residual, 1e-4);
    EXPECT_GE(axial, m.axial_lo) << "F = " << f * 1e12 << " pN";
    EXPECT_LE(axial, m.axial_hi) << "F = " << f * 1e12 << " pN";
    EXPECT_GE(transverse, m.transverse_lo) << "F = " << f * 1e12 << " pN";
    EXPECT_LE(transverse, m.transverse_hi) << "F = " << f * 1e12 << " pN";
    std::printf("F = %7.2f pN  D_A %.2f um (%+.1f %% vs mean)  D_T %.2f um (%+.1f %% vs mean)\n", f * 1e12, axial * 1e6,
                100 * (axial / m.axial_mean - 1), transverse * 1e6, 100 * (transverse / m.transverse_mean - 1));
    ++row;
  }
  EXPECT_EQ(row, mills.size());
  fs::remove_all(out);
  fs::remove(out.string() + ".log");
}

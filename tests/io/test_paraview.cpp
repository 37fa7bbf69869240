// ParaView opens the output as it is: pvbatch runs open_in_paraview.py on the example run.
// Long test: needs Debian's paraview package (pvbatch), skipped when it is absent.
#include "example_run.hpp"
#include "io_test_support.hpp"

#include <gtest/gtest.h>

namespace plexus::io {
namespace {

TEST(ParaView, PvbatchOpensBothSeriesAtBothTimes) {
  if (test::run("command -v pvbatch").exit_code != 0) {
    GTEST_SKIP() << "pvbatch not found (Debian packages paraview and python3-paraview provide it)";
  }
  const std::filesystem::path dir = test::scratch_directory();
  test::example::write_example_run(dir);
  const test::Command check = test::run("env -u PYTHONPATH pvbatch " PLEXUS_SOURCE_DIR
                                        "/tests/io/open_in_paraview.py '" + dir.string() + "'");
  EXPECT_EQ(check.exit_code, 0) << check.output;
  EXPECT_NE(check.output.find("OK"), std::string::npos) << check.output;
}

}  // namespace
}  // namespace plexus::io

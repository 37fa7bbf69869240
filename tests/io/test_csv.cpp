// CSV time series: header with units, exact round trip of the values, rows on disk as soon as
// they are appended, and a full disk reported.
#include "io_test_support.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/csv.hpp>

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace plexus::io {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> lines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> result;
  for (std::string line; std::getline(in, line);) result.push_back(line);
  return result;
}

std::vector<double> parse_row(const std::string& line) {
  std::vector<double> values;
  std::stringstream row(line);
  for (std::string cell; std::getline(row, cell, ',');) values.push_back(std::strtod(cell.c_str(), nullptr));
  return values;
}

TEST(Csv, CellMetricsHeaderNamesEveryColumnWithItsUnit) {
  const fs::path path = cell_metrics_path(test::scratch_directory(), 12);
  EXPECT_EQ(path.filename(), "cell_12.csv");
  CsvWriter writer(path, cell_metrics_columns());
  EXPECT_EQ(lines(path), (std::vector<std::string>{
                             "time [s],centroid_x [m],centroid_y [m],centroid_z [m],volume [m^3],area [m^2],"
                             "cross_section_area [m^2],taylor_deformation [1],cross_section_change [1],"
                             "principal_axis_angle [deg]"}));
}

// read_csv gives back the columns and the exact rows; a last row cut short (a killed writer) is
// dropped. Kills: keeping short rows (3 rows read), and splitting the unit at the first '[' (both checked).
TEST(Csv, ReadCsvGivesBackColumnsAndRows) {
  const fs::path path = test::scratch_directory() / "read.csv";
  {
    CsvWriter writer(path, {{"time", "s"}, {"cell_0 [x]_wall_distance", "m"}});
    writer.append(std::vector<double>{0.0, 1.0 / 3});
    writer.append(std::vector<double>{1e-3, -2.5e-7});
  }
  std::ofstream(path, std::ios::app) << "2e-3";
  const CsvTable t = read_csv(path);
  ASSERT_EQ(t.columns.size(), 2u);
  EXPECT_EQ(t.columns[1].name, "cell_0 [x]_wall_distance");
  EXPECT_EQ(t.columns[1].unit, "m");
  EXPECT_EQ(t.column("cell_0 [x]_wall_distance"), 1);
  EXPECT_EQ(t.column("nothing"), -1);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0], (std::vector<double>{0.0, 1.0 / 3}));
  EXPECT_EQ(t.rows[1], (std::vector<double>{1e-3, -2.5e-7}));
  EXPECT_THROW(read_csv(test::scratch_directory() / "missing.csv"), plexus::Error);
}

TEST(Csv, RowsAreOnDiskWhenAppendedAndRoundTripExactly) {
  const fs::path path = test::scratch_directory() / "series.csv";
  CsvWriter writer(path, cell_metrics_columns());
  // A healthy RBC: V = 94 um^3, A = 135 um^2 (Evans & Fung 1972); values chosen not to be short decimals.
  const std::vector<double> first{0.0, 1e-6 / 3, -2e-6, 7.25e-6, 94e-18, 135e-18, 0.1 * 4.5e-11, 0.0, 0.0, 90.0};
  const std::vector<double> second{1e-3, 1.1e-6, -2e-6, 7.25e-6, 94.000001e-18, 135e-18, 4.6e-11, 1.0 / 7, 0.1 / 3, -12.5};
  writer.append(first);
  ASSERT_EQ(lines(path).size(), 2u);  // read while the writer is still open: flushed
  EXPECT_EQ(parse_row(lines(path)[1]), first);
  writer.append(second);
  ASSERT_EQ(lines(path).size(), 3u);
  EXPECT_EQ(parse_row(lines(path)[2]), second);
}

TEST(Csv, WrongRowLengthAndFullDiskAreRefused) {
  const fs::path path = test::scratch_directory() / "series.csv";
  CsvWriter writer(path, {{"time", "s"}, {"volume", "m^3"}});
  try {
    writer.append(std::vector<double>{1.0});
    ADD_FAILURE() << "short row accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("row of 1 values for 2 columns"), std::string::npos) << e.what();
  }
  try {
    CsvWriter full("/dev/full", {{"time", "s"}});
    ADD_FAILURE() << "writing to /dev/full succeeded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos) << e.what();
    EXPECT_NE(e.fix().find("free disk space"), std::string::npos);
  }
}

TEST(Csv, ResumeDropsRowsAfterTheRestartTimeAndAppends) {
  const fs::path path = test::scratch_directory() / "series.csv";
  {
    CsvWriter writer(path, {{"time", "s"}, {"volume", "m^3"}});
    for (double t : {0.0, 1e-3, 2e-3, 3e-3}) writer.append(std::vector<double>{t, 94e-18 + t * 1e-15});
  }
  CsvWriter writer = CsvWriter::resume(path, {{"time", "s"}, {"volume", "m^3"}}, 1e-3);
  EXPECT_EQ(lines(path).size(), 3u);  // header, t = 0, t = 1 ms
  writer.append(std::vector<double>{1.5e-3, 1.0});
  const std::vector<std::string> text = lines(path);
  ASSERT_EQ(text.size(), 4u);
  EXPECT_EQ(text[0], "time [s],volume [m^3]");
  EXPECT_EQ(parse_row(text[2]), (std::vector<double>{1e-3, 94e-18 + 1e-3 * 1e-15}));
  EXPECT_EQ(parse_row(text[3]), (std::vector<double>{1.5e-3, 1.0}));

  try {
    CsvWriter::resume(path, {{"time", "s"}, {"area", "m^2"}}, 1e-3);
    ADD_FAILURE() << "resumed with another header";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("differs from 'time [s],area [m^2]'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace plexus::io

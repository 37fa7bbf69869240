// The time-point table and the comparison with frames (coupler/launcher/report.hpp) on synthetic
// run directories (scene.toml, cell_0.csv, walls.csv written here) and synthetic PNG masks.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "plexus/common/error.hpp"
#include "plexus/io/csv.hpp"
#include "png_writer.hpp"
#include "report.hpp"

namespace fs = std::filesystem;
using namespace plexus;

namespace {

fs::path fresh(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("plexus-report-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Table 1 of Djukic et al. 2016 (case 1): the listed times and the percentage errors.
const std::vector<double> table1_ms{0, 8, 18, 28, 40};
const std::vector<double> table1_error{1.741, -1.882, 2.801, -2.012, 5.405};

// Light rectangles of a given pixel count (w x h) on black, with a light 2 x 2 speck apart from it.
void write_frame(const fs::path& path, int w, int h, bool light = true) {
  const int width = w + 10, height = h + 10;
  std::vector<std::uint8_t> g(static_cast<std::size_t>(width) * height, light ? 0 : 255);
  const std::uint8_t cell = light ? 255 : 0;
  for (int y = 2; y < 2 + h; ++y)
    for (int x = 2; x < 2 + w; ++x) g[y * width + x] = cell;
  for (int y = height - 3; y < height - 1; ++y)
    for (int x = width - 3; x < width - 1; ++x) g[y * width + x] = cell;
  test::write_gray_png(path, width, height, g);
}

// A run of 40 ms with [output] times at Table 1's times and outputs also every 2 ms; the listed
// times fall between steps (dt = 4e-5 ms), so their rows are 0.04 us off. Cross-section areas A(t)
// = A_frame (1 + e/100) for the frames written by write_frames, so the errors are Table 1's.
// `end` cuts the series short (an interrupted run).
constexpr double pixel = 0.5e-6;
const int frame_w[] = {20, 22, 24, 26, 28}, frame_h = 15;

fs::path synthetic_run(const std::string& name, double end_ms = 40) {
  const fs::path run = fresh(name);
  std::ofstream(run / "scene.toml") << R"([time]
duration = "40 ms"
[output]
every = 50
times = ["0 ms", "8 ms", "18 ms", "28 ms", "40 ms"]
)";
  io::CsvWriter cell(run / "cell_0.csv", io::cell_metrics_columns());
  io::CsvWriter walls(run / "walls.csv", {{"time", "s"}, {"membrane_0_wall_distance", "m"}, {"membrane_0_nodes_in_solid", "1"}});
  std::size_t listed = 0;
  for (double ms = 0; ms <= end_ms + 1e-9; ms += 2) {
    double t = ms * 1e-3;
    double a = 100e-12;
    for (std::size_t k = 0; k < table1_ms.size(); ++k)
      if (std::abs(table1_ms[k] - ms) < 1e-9) {
        t += (k % 2 ? 4e-8 : -4e-8) * (k > 0);  // the nearest step
        a = frame_w[k] * frame_h * pixel * pixel * (1 + table1_error[k] / 100);
        ++listed;
      }
    // time, centroid x y z, volume, area, cross-section, Taylor, change, angle
    const double row[] = {t, 10e-6 + ms * 1e-6, 5e-6, 2e-6, 90e-18, 130e-18, a, 0.1, a / 100e-12 - 1, 12.5};
    cell.append(row);
    const double w[] = {t, 1.5e-6 - ms * 1e-8, 0};
    walls.append(w);
  }
  (void)listed;
  return run;
}

void write_frames(const fs::path& dir) {
  fs::create_directories(dir);
  for (std::size_t k = 0; k < table1_ms.size(); ++k) write_frame(dir / report::frame_name(table1_ms[k] * 1e-3), frame_w[k], frame_h);
}

}  // namespace

// A frame's cell area is the pixel count of its largest light component: an ellipse of semi-axes
// a, b pixels (pixel centres inside) against pi a b. Each pixel column holds the centres within
// an interval of length 2 h(x), counted to within 1, and the columns' sum of 2 h(x) is the
// midpoint rule of the area (error below 1 pixel here): |N - pi a b| <= 2a + 1. Away from it a
// 3 x 3 speck and a smaller ellipse are not the cell. Kills: counting every cell pixel (adds the
// speck and the second ellipse; checked), and light/dark swapped in cell_pixels (counts the background; checked).
TEST(Report, FrameAreaOfAnEllipseIsPiABWithinTheStaircase) {
  const int width = 160, height = 100;
  const double a = 40, b = 25, cx = 60.3, cy = 50.6;
  std::vector<std::uint8_t> g(static_cast<std::size_t>(width) * height, 0);
  long inside = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double u = (x + 0.5 - cx) / a, v = (y + 0.5 - cy) / b;
      if (u * u + v * v <= 1) {
        g[y * width + x] = 255;
        ++inside;
      }
      const double s = (x + 0.5 - 135) / 10, t = (y + 0.5 - 50) / 8;  // a second, smaller ellipse
      if (s * s + t * t <= 1) g[y * width + x] = 200;
    }
  for (int y = 2; y < 5; ++y)
    for (int x = 150; x < 153; ++x) g[y * width + x] = 255;  // speck
  g[5 * width + 153] = 255;                                   // touching the speck diagonally only
  const fs::path dir = fresh("ellipse");
  test::write_gray_png(dir / "frame.png", width, height, g);
  const std::size_t n = report::cell_pixels(fluid::read_mask_png((dir / "frame.png").string()), true);
  EXPECT_EQ(static_cast<long>(n), inside);
  EXPECT_NEAR(double(n), std::numbers::pi * a * b, 2 * a + 1);
  // Dark cells: the inverted frame gives the same cell.
  for (auto& v : g) v = static_cast<std::uint8_t>(255 - v);
  test::write_gray_png(dir / "dark.png", width, height, g);
  EXPECT_EQ(report::cell_pixels(fluid::read_mask_png((dir / "dark.png").string()), false), n);
}

// The table picks, for each listed time, the output nearest to it (here 0.04 us off), with the
// metrics of cell_0.csv and the wall distance of walls.csv at the same output; an interrupted run
// lists the times it has not reached. Kills: taking the first row after t instead of the nearest
// (18 ms, 0.04 us before its row, -> the 20 ms row), and no "missing" check (40 ms -> the 30 ms row); both checked.
TEST(Report, TableHasTheListedTimesAndTheirOutputs) {
  const fs::path run = synthetic_run("table");
  const report::Table t = report::time_point_table(run);
  ASSERT_EQ(t.cells, 1);
  ASSERT_EQ(t.rows.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    const auto& r = t.rows[k];
    EXPECT_DOUBLE_EQ(r.listed_time, table1_ms[k] * 1e-3);
    EXPECT_NEAR(r.time, table1_ms[k] * 1e-3, 5e-8);
    EXPECT_NEAR(r.centroid_x, 10e-6 + table1_ms[k] * 1e-6, 1e-15) << k;
    EXPECT_NEAR(r.wall_distance, 1.5e-6 - table1_ms[k] * 1e-8, 1e-18) << k;
    EXPECT_EQ(r.angle, 12.5);
  }
  EXPECT_TRUE(t.missing.empty());
  const std::string md = report::table_markdown(t);
  EXPECT_NE(md.find("| 0 | 8 | "), std::string::npos) << md;
  EXPECT_EQ(report::print_table(run), 0);
  EXPECT_TRUE(fs::exists(run / "table.md"));
  std::ifstream csv(run / "table.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("cell,time [ms],", 0), 0u) << header;

  const report::Table cut = report::time_point_table(synthetic_run("interrupted", 30));
  EXPECT_EQ(cut.rows.size(), 4u);
  ASSERT_EQ(cut.missing.size(), 1u);
  EXPECT_DOUBLE_EQ(cut.missing[0], 40e-3);
}

// Frames with the areas of a run whose simulated areas exceed them by Table 1's errors: the
// comparison gives back those errors, their mean, and sqrt(sum e^2) = 6.905 %, the 6.91 % the seed
// reports as its standard deviation (the sample standard deviation of these errors is 3.18 %).
// Kills: error relative to the simulated area (e.g. 1.741 -> 1.711), the sign reversed, the
// sample deviation with n instead of n - 1 (2.841 %), and a missing frame not being skipped.
TEST(Report, ComparisonGivesTheSeedsErrorsAndDeviation) {
  const fs::path run = synthetic_run("compare");
  const fs::path frames = run / "frames";
  write_frames(frames);
  const report::Comparison c = report::compare(run, frames, pixel, true, 0);
  ASSERT_EQ(c.rows.size(), 5u);
  double mean = 0;
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_NEAR(c.rows[k].measured, frame_w[k] * frame_h * pixel * pixel, 1e-24);
    EXPECT_NEAR(c.rows[k].error, table1_error[k], 1e-9) << k;
    mean += table1_error[k] / 5;
  }
  EXPECT_NEAR(c.mean, mean, 1e-9);
  EXPECT_NEAR(c.seed_deviation, 6.9051267186055, 1e-9);  // sqrt(47.680775): printed 6.91 by the seed
  EXPECT_NEAR(c.deviation, 3.1762010799066, 1e-9);        // Python's statistics.stdev of the errors
  const std::string text = report::comparison_text(c);
  EXPECT_NE(text.find("| 8 | 82.50 | "), std::string::npos) << text;  // 22 x 15 pixels of 0.25 um^2
  EXPECT_NE(text.find("-1.882"), std::string::npos) << text;

  fs::remove(frames / "18ms.png");
  const report::Comparison four = report::compare(run, frames, pixel, true, 0);
  EXPECT_EQ(four.rows.size(), 4u);
  EXPECT_EQ(four.absent, (std::vector<std::string>{"18ms.png"}));
}

// No frame named after a time of the table: the error names the rule and the expected files.
// Kills: a fix message without the expected names.
TEST(Report, NoMatchingFrameNamesTheRule) {
  const fs::path run = synthetic_run("noframe");
  const fs::path frames = run / "frames";
  fs::create_directories(frames);
  write_frame(frames / "t008ms.png", 10, 10);
  try {
    report::compare(run, frames, pixel, true, 0);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(e.fix().find("0ms.png, 8ms.png, 18ms.png"), std::string::npos) << e.message();
  }
  EXPECT_EQ(report::frame_name(2.5e-3), "2.5ms.png");
  EXPECT_EQ(report::frame_name(0), "0ms.png");
}

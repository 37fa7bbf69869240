// Segmentation of mask images (mask.hpp): Otsu's threshold, holes filled and specks removed,
// the segmented section written back as a PNG, round vessels from the distance transform, the
// shipped synthetic plexus and its fluorescence-like frame, and the scene keys through
// `plexus check --mask-out`. Images are built in memory (MaskImage) unless a file is the point.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/fluid/inlet.hpp"
#include "plexus/fluid/mask.hpp"
#include "plexus/fluid/shapes.hpp"

namespace plexus::fluid {
namespace {

std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(PLEXUS_BINARY_DIR) / "tests" / "fluid" / "mask_segmentation";
  std::filesystem::create_directories(dir);
  return dir / name;
}

// An image from rows of '#' (gray 1) and '.' (gray 0), top row first.
MaskImage picture(const std::vector<std::string>& rows) {
  MaskImage im;
  im.width = static_cast<int>(rows[0].size());
  im.height = static_cast<int>(rows.size());
  for (const auto& r : rows)
    for (char c : r) im.gray.push_back(c == '#' ? 1.0 : 0.0);
  return im;
}

// The section of a segmentation in the same notation ('#' fluid), top row first.
std::vector<std::string> rows_of(const MaskSegmentation& m) {
  std::vector<std::string> rows;
  for (int j = m.ny - 1; j >= 0; --j) {
    std::string r;
    for (int i = 0; i < m.nx; ++i) r += m.solid[i + static_cast<std::size_t>(m.nx) * j] ? '.' : '#';
    rows.push_back(r);
  }
  return rows;
}

MaskExtrusion one_to_one(int depth = 1) {  // pixel = cell = 1 um
  MaskExtrusion e;
  e.pixel_size = 1e-6;
  e.dx = 1e-6;
  e.depth = depth;
  e.peak_velocity = 0.01;
  return e;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_FALSE(e.fix().empty());
    return e.what();
  }
  return "";
}

// A deterministic bimodal 8-bit image: two overlapping bell-shaped populations (sums of three
// uniform deviates of a fixed linear congruential generator), 3/5 dark around 0.3, 2/5 bright
// around 0.65, so Otsu's maximum is unique.
MaskImage bimodal() {
  MaskImage im;
  im.width = 200;
  im.height = 100;
  std::uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / double(1ull << 53);
  };
  for (int n = 0; n < im.width * im.height; ++n) {
    const double bell = (uniform() + uniform() + uniform()) / 3 - 0.5;  // in (-1/2, 1/2)
    const double gray = n % 5 < 3 ? 0.30 + 0.5 * bell : 0.65 + 0.4 * bell;
    im.gray.push_back(std::round(255 * std::clamp(gray, 0.0, 1.0)) / 255);
  }
  return im;
}

// Checked to fail when the histogram split is off by one (omega and mu accumulated after
// sigma_B^2(k) is taken, i.e. class 0 = bins 0..k-1): the threshold moves one bin, 1/256.
TEST(MaskSegmentation, OtsuMatchesABruteForceSearchOfTheBetweenClassVariance) {
  const MaskImage im = bimodal();
  // Brute force on the pixels: for every 8-bit split level k (class 0: level <= k), the
  // between-class variance w0 w1 (m0 - m1)^2 from the classes' own means.
  int best_k = -1;
  double best = -1;
  for (int k = 0; k < 255; ++k) {
    double n0 = 0, n1 = 0, s0 = 0, s1 = 0;
    for (double g : im.gray) {
      const long level = std::lround(255 * g);
      (level <= k ? n0 : n1) += 1;
      (level <= k ? s0 : s1) += level;
    }
    if (n0 == 0 || n1 == 0) continue;
    const double w0 = n0 / (n0 + n1), w1 = 1 - w0, m0 = s0 / n0, m1 = s1 / n1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best * (1 + 1e-12)) best = between, best_k = k;
  }
  ASSERT_GT(best_k, 60);
  ASSERT_LT(best_k, 180);
  EXPECT_DOUBLE_EQ(otsu_threshold(im), (best_k + 1) / 256.0) << "brute-force level " << best_k;
  // Every bright pixel (level > best_k) is above the threshold and every dark one below.
  const double t = otsu_threshold(im);
  for (double g : im.gray) EXPECT_EQ(g > t, std::lround(255 * g) > best_k);
}

// Checked to fail when the plateau's middle is replaced by its first split (threshold 1/256
// above the dark level: 52 / 256 instead of 128 / 256).
TEST(MaskSegmentation, OtsuSplitsATwoLevelImageHalfWayAndRefusesOneLevel) {
  MaskImage im = picture({"..##", "..##"});
  for (double& g : im.gray) g = g > 0 ? 204 / 255.0 : 51 / 255.0;
  EXPECT_DOUBLE_EQ(otsu_threshold(im), 0.5);
  const MaskImage flat = picture({"####"});
  EXPECT_NE(error_of([&] { otsu_threshold(flat); }).find("single gray level"), std::string::npos);
}

// A channel (rows 2-6) with a one-cell hole, a pillar of two face neighbours, a pillar of two
// diagonal neighbours and a one-cell bump on the inlet edge; above it a thin thread joining inlet
// and outlet (16 cells), a dead end from the inlet (3 cells) and a speck (2 cells).
const std::vector<std::string> cluttered = {
    "................",  //
    "###.........##..",  // dead end, speck
    "................",  //
    "################",  // thread
    "................",  //
    "################",  //
    "############.###",  // diagonal pillar (upper cell)
    "####.###..###.##",  // hole, two-cell pillar, diagonal pillar (lower cell)
    ".###############",  // bump on the inlet edge
    "################",  //
    "................",  //
    "................",  //
};

// Checked to fail (each applied, seen failing, reverted): islands compared with <= instead of <
// (the two-cell pillar, exactly min_pillar_area, filled); islands 4-connected (the diagonal
// pillar split into two one-cell holes and filled); the edge rule dropped (the bump filled);
// specks as components touching the inlet OR the outlet (the dead end kept).
TEST(MaskSegmentation, HolesFilledAndSpecksRemoved) {
  MaskExtrusion e = one_to_one();
  e.min_pillar_area = 2e-12;   // 2 cells
  e.min_vessel_area = 20e-12;  // the thread (16 cells) is too small, the channel (75) is not
  const MaskSegmentation m = segment_mask(picture(cluttered), e);
  EXPECT_EQ(m.thresholded_fluid, 3u + 2u + 16u + 74u);
  EXPECT_EQ(m.holes_filled, 1);
  EXPECT_EQ(m.hole_cells, 1u);
  EXPECT_EQ(m.specks_removed, 3);
  EXPECT_EQ(m.speck_cells, 3u + 2u + 16u);
  EXPECT_EQ(m.small_networks, 1);
  EXPECT_EQ(m.networks, 1);
  const std::vector<std::string> cleaned = {
      "................", "................", "................", "................",
      "................", "################", "############.###", "########..###.##",
      ".###############", "################", "................", "................",
  };
  EXPECT_EQ(rows_of(m), cleaned);
  const std::string summary = m.summary();
  EXPECT_NE(summary.find("1 holes filled (1 cells"), std::string::npos) << summary;
  EXPECT_NE(summary.find("3 specks removed (21 cells"), std::string::npos) << summary;
  EXPECT_NE(summary.find("1 joining but below min_vessel_area"), std::string::npos) << summary;
  // With both areas off only the components that do not join inlet and outlet go.
  const MaskSegmentation plain = segment_mask(picture(cluttered), one_to_one());
  EXPECT_EQ(plain.holes_filled, 0);
  EXPECT_EQ(plain.specks_removed, 2);
  EXPECT_EQ(plain.networks, 2);
  // The 3-D geometry is the cleaned section extruded.
  const Geometry g = mask_geometry(picture(cluttered), e);
  EXPECT_EQ(g.fluid_count(), 75u);
}

TEST(MaskSegmentation, RefusesWhenOnlyPathsBelowMinVesselAreaJoinInletAndOutlet) {
  MaskExtrusion e = one_to_one();
  e.min_vessel_area = 100e-12;
  const std::string msg = error_of([&] { segment_mask(picture(cluttered), e); });
  EXPECT_NE(msg.find("smaller than min_vessel_area"), std::string::npos) << msg;
  // No path at all: the message of mask_geometry as before the clean-up existed.
  EXPECT_NE(error_of([&] { segment_mask(picture({"###.....", "........", ".....###"}), one_to_one()); })
                .find("no fluid path"),
            std::string::npos);
}

// Checked to fail when write_mask_png flips the rows (the section comes back upside down).
TEST(MaskSegmentation, SegmentedMaskRoundTripsThroughPng) {
  MaskExtrusion e = one_to_one();
  e.min_pillar_area = 2e-12;
  const MaskSegmentation m = segment_mask(picture(cluttered), e);
  const std::string path = scratch("segmented.png").string();
  write_mask_png(path, m.image());
  const MaskImage back = read_mask_png(path);
  EXPECT_EQ(back.width, m.nx);
  EXPECT_EQ(back.height, m.ny);
  EXPECT_EQ(back.gray, m.image().gray);
  EXPECT_EQ(segment_mask(back, one_to_one()).solid, m.solid);
  // Any multiple of 1/255 comes back exactly.
  MaskImage ramp;
  ramp.width = 256;
  ramp.height = 1;
  for (int v = 0; v < 256; ++v) ramp.gray.push_back(v / 255.0);
  write_mask_png(scratch("ramp.png").string(), ramp);
  const MaskImage ramp_back = read_mask_png(scratch("ramp.png").string());
  for (int v = 0; v < 256; ++v) EXPECT_DOUBLE_EQ(ramp_back.gray[v], v / 255.0);
  EXPECT_NE(error_of([&] { write_mask_png(scratch("no/such/dir/x.png").string(), ramp); }).find("cannot write"),
            std::string::npos);
}

// A straight vessel `width` cells wide (2 solid rows above and below) along x.
MaskImage straight_vessel(int width, int length = 6) {
  std::vector<std::string> rows(2, std::string(length, '.'));
  for (int j = 0; j < width; ++j) rows.push_back(std::string(length, '#'));
  rows.insert(rows.end(), 2, std::string(length, '.'));
  return picture(rows);
}

// Checked to fail when local_half_width takes disc centres at the cell centres only (fine points
// with a or b odd skipped, and the containment shortcut dropped, which would otherwise skip the
// centres too): an even width, whose axis lies between cell centres, then gets h = width/2 - 1/2
// (4.5 instead of 5 for width 10).
TEST(MaskSegmentation, StraightVesselBecomesARoundTube) {
  for (int width : {9, 10, 20}) {
    SCOPED_TRACE("width " + std::to_string(width));
    MaskExtrusion e = one_to_one(0);
    e.construction = Construction::Round;
    const MaskImage im = straight_vessel(width);
    MaskSegmentation m;
    const Geometry g = mask_geometry(im, e, &m);
    const double h = width / 2.0;
    EXPECT_DOUBLE_EQ(m.widest_half_width, h);
    for (double hp : local_half_width(m)) EXPECT_TRUE(hp == 0 || hp == h) << hp;
    EXPECT_EQ(g.nz, 2 * static_cast<int>(std::ceil(h)) + 2);  // one solid layer above and below
    const double yc = 2 + (width - 1) / 2.0, zc = (g.nz - 1) / 2.0;
    // Exactly the cells whose centre lies within h of the axis, in every slice along x.
    std::size_t area = 0;
    for (int z = 0; z < g.nz; ++z)
      for (int y = 0; y < g.ny; ++y) {
        const bool inside = (y - yc) * (y - yc) + (z - zc) * (z - zc) <= h * h + 1e-9;
        area += inside;
        for (int x = 0; x < g.nx; ++x) ASSERT_EQ(!g.is_solid(x, y, z), inside) << x << " " << y << " " << z;
      }
    // A staircase circle of cell centres: |A - pi h^2| below half the perimeter times dx, pi h
    // (measured: width 9: 62 cells vs 63.6, -2.5 %; 10: 80 vs 78.5, +1.9 %; 20: 316 vs 314.2, +0.6 %).
    const double exact = std::numbers::pi * h * h;
    EXPECT_LE(std::abs(double(area) - exact), std::numbers::pi * h) << area << " vs " << exact;
    std::printf("round tube of half-width %g cells: cross-section %zu cells, pi h^2 = %.2f (%+.2f %%)\n", h, area,
                exact, 100 * (area - exact) / exact);
    // The inlet's Poiseuille profile (inlet.hpp) on the round cross-section: zero off it, positive
    // on it, and a mean of 1/2 of the peak as for u = 1 - r^2/h^2 (measured 0.497-0.501).
    ASSERT_EQ(g.inlet_profile.size(), std::size_t(g.ny) * g.nz);
    double sum = 0;
    std::size_t open = 0;
    for (int z = 0; z < g.nz; ++z)
      for (int y = 0; y < g.ny; ++y) {
        const double u = g.inlet_profile[y + std::size_t(g.ny) * z];
        if (g.is_solid(0, y, z)) {
          EXPECT_EQ(u, 0.0);
        } else {
          EXPECT_GT(u, 0.0);
          sum += u;
          ++open;
        }
      }
    std::printf("  inlet profile mean / peak %.4f (circle: 0.5)\n", sum / open);
    EXPECT_NEAR(sum / open, 0.5, 0.04);
  }
}

TEST(MaskSegmentation, RoundVesselsKeepTheSectionsConnectionsAndAGivenDepthCutsThem) {
  // A vessel of 3 cells splitting around a solid island into two that widen to 7 cells, joined again.
  const std::vector<std::string> fork = {
      "..................", "........##########", "....##############", "#########.....####",
      "########.......###", "#########.....####", "....##############", "........##########",
      "..................",
  };
  MaskExtrusion e = one_to_one(0);
  e.construction = Construction::Round;
  MaskSegmentation m;
  const Geometry g = mask_geometry(picture(fork), e, &m);
  EXPECT_TRUE(inlet_reaches_outlet(g));
  // Every fluid cell of the section has fluid next to the mid-plane, and nothing else is fluid.
  const double zc = (g.nz - 1) / 2.0;
  for (int y = 0; y < g.ny; ++y)
    for (int x = 0; x < g.nx; ++x) {
      const bool section_fluid = !m.solid[x + std::size_t(g.nx) * y];
      EXPECT_EQ(!g.is_solid(x, y, static_cast<int>(std::floor(zc))), section_fluid) << x << " " << y;
      for (int z = 0; z < g.nz; ++z)
        if (!section_fluid) {
          EXPECT_TRUE(g.is_solid(x, y, z));
        }
    }
  // A depth below the widest vessel: the tubes are cut by the plates, the network stays joined.
  e.depth = 3;
  const Geometry flat = mask_geometry(picture(fork), e);
  EXPECT_EQ(flat.nz, 3);
  EXPECT_TRUE(inlet_reaches_outlet(flat));
}

std::string shipped(const std::string& name) { return std::string(PLEXUS_SOURCE_DIR) + "/configs/geometry/" + name; }

TEST(MaskSegmentation, ShippedPlexusMaskAndItsFluorescenceFrame) {
  // configs/geometry/plexus_100um.png (scripts/make_plexus_100um.py: 320 x 200 px at 0.5 um,
  // fluid fraction 0.5177, 21 pillars of 2.2-4 um): taken as it is at the pixel size.
  MaskExtrusion e;
  e.pixel_size = 0.5e-6;
  e.dx = 0.5e-6;
  e.depth = 1;
  e.min_pillar_area = 2e-12;  // below the smallest pillar, pi (1.1 um)^2 = 3.7 um^2
  const MaskSegmentation clean = segment_mask(read_mask_png(shipped("plexus_100um.png")), e);
  EXPECT_EQ(clean.nx, 320);
  EXPECT_EQ(clean.ny, 200);
  EXPECT_EQ(clean.holes_filled, 0);    // every pillar kept
  EXPECT_EQ(clean.specks_removed, 0);  // one network
  EXPECT_EQ(clean.networks, 1);
  EXPECT_NEAR(double(clean.thresholded_fluid) / (320 * 200), 0.5177, 5e-5);
  // The fluorescence-like frame: Otsu, then the clean-up removes the autofluorescent specks in
  // the tissue and fills the dark dots in the lumen; what is left differs from the lumen mask
  // almost only along the blurred and noisy walls.
  e.otsu = true;
  const MaskSegmentation frame = segment_mask(read_mask_png(shipped("plexus_100um_fluorescence.png")), e);
  std::printf("fluorescence frame: %s", frame.summary().c_str());
  EXPECT_GT(frame.threshold, 0.3);
  EXPECT_LT(frame.threshold, 0.6);
  EXPECT_GE(frame.holes_filled, 20);
  EXPECT_GE(frame.specks_removed, 12);
  EXPECT_EQ(frame.networks, 1);
  // A cell is "at a wall" if the lumen mask has both fluid and solid within one cell of it.
  auto at_wall = [&](int i, int j) {
    bool fluid = false, solid = false;
    for (int b = std::max(0, j - 1); b <= std::min(clean.ny - 1, j + 1); ++b)
      for (int a = std::max(0, i - 1); a <= std::min(clean.nx - 1, i + 1); ++a)
        (clean.solid[a + std::size_t(clean.nx) * b] ? solid : fluid) = true;
    return fluid && solid;
  };
  std::size_t differ = 0, off_wall = 0;
  for (int j = 0; j < clean.ny; ++j)
    for (int i = 0; i < clean.nx; ++i) {
      const std::size_t c = i + std::size_t(clean.nx) * j;
      if (clean.solid[c] == frame.solid[c]) continue;
      ++differ;
      off_wall += !at_wall(i, j);
    }
  std::printf("fluorescence frame: %zu of %zu cells differ from the lumen mask, %zu of them away from a wall\n", differ,
              clean.solid.size(), off_wall);
  // Measured 1241 (1.9 %), mostly edges moved by the uneven light; 29 away from a wall: noise
  // pixels on the dim right side chained to a wall (part of the tissue, so not a hole) and a
  // blurred speck joined to a vessel.
  EXPECT_LT(differ, clean.solid.size() / 40);
  EXPECT_LT(off_wall, clean.solid.size() / 1000);
}

// `plexus check --mask-out`: the scene keys of a mask (threshold = "otsu", the clean-up areas,
// construction = "round" without a depth) reach the geometry and the segmented section is written.
TEST(MaskSegmentation, PlexusCheckWritesTheSegmentedMask) {
  if (!std::filesystem::exists(std::string(PLEXUS_BINARY_DIR) + "/bin/plexus")) GTEST_SKIP() << "no launcher built";
  const std::filesystem::path dir = scratch("scene");
  std::filesystem::create_directories(dir / "geometry");
  MaskImage vessel = straight_vessel(8, 30);
  for (std::size_t i = 0; i < vessel.gray.size(); ++i) vessel.gray[i] = vessel.gray[i] > 0 ? 0.2 : 0.8;  // dark lumen
  vessel.gray[3 * 30 + 10] = 0.8;  // a one-pixel hole in the lumen (rows 2-9)
  write_mask_png((dir / "geometry/vessel.png").string(), vessel);
  std::ofstream(dir / "round.toml") << R"([scene]
name = "round-vessel"
[domain]
dx = "1 um"
[geometry]
shape = "mask"
image = "geometry/vessel.png"
pixel_size = "1 um"
threshold = "otsu"
fluid = "dark"
min_pillar_area = "1.5 um^2"
construction = "round"
[boundaries]
x = "inlet-outlet"
y = "walls"
z = "walls"
peak_velocity = "60 um/s"
[fluid]
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = 1.0
[time]
steps = 10
)";
  const std::filesystem::path out = dir / "checked" / "geometry_mask.png";
  std::filesystem::remove(out);
  auto run = [](const std::string& args) {
    const std::string cmd = std::string(PLEXUS_BINARY_DIR) + "/bin/plexus check " + args + " 2>&1";
    std::string text;
    FILE* p = popen(cmd.c_str(), "r");
    std::array<char, 4096> buf;
    while (fgets(buf.data(), buf.size(), p)) text += buf.data();
    return std::pair{pclose(p), text};
  };
  const auto [status, text] = run("'" + (dir / "round.toml").string() + "' --mask-out '" + out.string() + "'");
  ASSERT_EQ(status, 0) << text;
  EXPECT_NE(text.find("(Otsu)"), std::string::npos) << text;
  EXPECT_NE(text.find("1 holes filled"), std::string::npos) << text;
  EXPECT_NE(text.find("round vessels: widest half-width 4 um, 10 cells deep"), std::string::npos) << text;
  const MaskImage written = read_mask_png(out.string());
  ASSERT_EQ(written.width, 30);
  ASSERT_EQ(written.height, 12);
  for (int r = 0; r < 12; ++r) EXPECT_EQ(written.gray[r * 30 + 10], r >= 2 && r < 10 ? 1.0 : 0.0) << r;
  // A word other than "otsu" is refused naming the key and the fix.
  std::ifstream in(dir / "round.toml");
  std::string scene((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  scene.replace(scene.find("\"otsu\""), 6, "\"auto\"");
  std::ofstream(dir / "bad.toml") << scene;
  const auto [bad_status, bad_text] = run("'" + (dir / "bad.toml").string() + "'");
  EXPECT_NE(bad_status, 0);
  EXPECT_NE(bad_text.find("geometry.threshold"), std::string::npos) << bad_text;
  EXPECT_NE(bad_text.find("otsu"), std::string::npos) << bad_text;
}

}  // namespace
}  // namespace plexus::fluid

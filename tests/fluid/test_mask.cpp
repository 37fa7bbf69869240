// Mask images (mask.hpp): PNG formats, threshold and colour, resampling, extrusion, and the
// refusals. Every image is written here with libpng, so the expected cells follow from the pixels.
#include <gtest/gtest.h>
#include <png.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/fluid/inlet.hpp"
#include "plexus/fluid/mask.hpp"

namespace plexus::fluid {
namespace {

std::string image_path(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(PLEXUS_BINARY_DIR) / "tests" / "fluid" / "mask_images";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// Writes rows of raw PNG samples (16-bit samples big-endian); palette only for PNG_COLOR_TYPE_PALETTE.
std::string write_png(const std::string& name, int width, int height, int bit_depth, int colour_type,
                      const std::vector<png_byte>& samples, const std::vector<png_color>& palette = {}) {
  const std::string path = image_path(name);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, width, height, bit_depth, colour_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (!palette.empty()) png_set_PLTE(png, info, palette.data(), static_cast<int>(palette.size()));
  png_write_info(png, info);
  const std::size_t row_bytes = samples.size() / height;
  for (int y = 0; y < height; ++y) png_write_row(png, samples.data() + row_bytes * y);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
  return path;
}

// An 8-bit gray image from rows of '#' (value on) and '.' (value off), top row first.
std::string write_gray(const std::string& name, const std::vector<std::string>& rows, png_byte on = 255, png_byte off = 0) {
  std::vector<png_byte> samples;
  for (const auto& r : rows)
    for (char c : r) samples.push_back(c == '#' ? on : off);
  return write_png(name, static_cast<int>(rows[0].size()), static_cast<int>(rows.size()), 8, PNG_COLOR_TYPE_GRAY,
                   samples);
}

MaskExtrusion extrusion(double pixel, double dx, int depth, double threshold = 0.5) {
  MaskExtrusion e;
  e.pixel_size = pixel;
  e.dx = dx;
  e.depth = depth;
  e.threshold = threshold;
  e.peak_velocity = 0.01;
  return e;
}

// Fluid flags of the z = 0 plane, printed top row first like the image.
std::vector<std::string> section(const Geometry& g) {
  std::vector<std::string> rows;
  for (int y = g.ny - 1; y >= 0; --y) {
    std::string r;
    for (int x = 0; x < g.nx; ++x) r += g.is_solid(x, y, 0) ? '.' : '#';
    rows.push_back(r);
  }
  return rows;
}

const std::vector<std::string> channel = {"........", "########", "########", "........"};

TEST(Mask, ThresholdAndColour) {
  const std::string path = write_gray("gray8.png", channel, 255, 100);  // background 100/255 = 0.392
  const Geometry g = mask_geometry(path, extrusion(1e-6, 1e-6, 3));
  EXPECT_EQ(section(g), channel);
  EXPECT_DOUBLE_EQ(g.fluid_fraction(), 0.5);
  // Below the background's gray level everything is fluid.
  EXPECT_DOUBLE_EQ(mask_geometry(path, extrusion(1e-6, 1e-6, 3, 0.3)).fluid_fraction(), 1.0);
  MaskExtrusion dark = extrusion(1e-6, 1e-6, 3);
  dark.fluid = FluidColour::Dark;
  EXPECT_EQ(section(mask_geometry(path, dark)), (std::vector<std::string>{"########", "........", "........", "########"}));
}

TEST(Mask, ExtrusionFacesAndPlacement) {
  const Geometry g = mask_geometry(write_gray("extrude.png", channel), extrusion(2e-6, 2e-6, 5));
  EXPECT_EQ(g.nx, 8);
  EXPECT_EQ(g.ny, 4);
  EXPECT_EQ(g.nz, 5);
  for (int z = 0; z < 5; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 8; ++x) EXPECT_EQ(g.is_solid(x, y, z), g.is_solid(x, y, 0));
  EXPECT_EQ(g.face(Face::XMin).kind, BoundaryKind::VelocityInlet);
  EXPECT_EQ(g.face(Face::XMin).peak_velocity, 0.01);
  EXPECT_EQ(g.face(Face::XMax).kind, BoundaryKind::Outlet);
  for (Face f : {Face::YMin, Face::YMax, Face::ZMin, Face::ZMax}) EXPECT_EQ(g.face(f).kind, BoundaryKind::Wall);
  EXPECT_EQ(g.dx, 2e-6);
  EXPECT_EQ(g.origin, (std::array<double, 3>{1e-6, 1e-6, 1e-6}));
  // The inlet profile lives on the open slot only, with its maximum 1 in the slot's middle.
  ASSERT_EQ(g.inlet_profile.size(), 4u * 5u);
  EXPECT_EQ(g.inlet_profile[0 + 4 * 2], 0.0);
  EXPECT_NEAR(g.inlet_profile[1 + 4 * 2], 1.0, 1e-12);
  EXPECT_NEAR(g.inlet_profile[2 + 4 * 2], 1.0, 1e-12);
}

TEST(Mask, UpsamplingKeepsThePixelEdges) {
  // Pixel 2 um, dx 1 um: the two-pixel slot (y from 2 to 6 um) becomes four cells.
  const Geometry g = mask_geometry(write_gray("up.png", channel), extrusion(2e-6, 1e-6, 1));
  EXPECT_EQ(g.nx, 16);
  EXPECT_EQ(g.ny, 8);
  for (int y = 0; y < 8; ++y) EXPECT_EQ(g.is_solid(5, y, 0), y < 2 || y > 5) << y;
}

TEST(Mask, DownsamplingAveragesThePixels) {
  // Pixel 1 um, dx 2 um: each cell averages 2 x 2 pixels.
  const std::vector<std::string> fine = {"..........", "..........", "##########", "##########",
                                         "##########", "##########", "..........", ".........."};
  const Geometry g = mask_geometry(write_gray("down.png", fine), extrusion(1e-6, 2e-6, 1));
  EXPECT_EQ(g.nx, 5);
  EXPECT_EQ(g.ny, 4);
  EXPECT_EQ(section(g), (std::vector<std::string>{".....", "#####", "#####", "....."}));
  // A non-integer ratio rounds the lattice size: 10 px * 1 um / 1.5 um = 6.67 -> 7 cells.
  EXPECT_EQ(mask_geometry(image_path("down.png"), extrusion(1e-6, 1.5e-6, 1)).nx, 7);
}

TEST(Mask, SixteenBitGrayKeepsItsPrecision) {
  // Background 32768 / 65535 = 0.500008 is solid at threshold 0.5005; reduced to 8 bits it would
  // become 128 / 255 = 0.50196 and turn fluid.
  std::vector<png_byte> samples;
  for (const auto& r : channel)
    for (char c : r) {
      const unsigned v = c == '#' ? 65535u : 32768u;
      samples.push_back(static_cast<png_byte>(v >> 8));
      samples.push_back(static_cast<png_byte>(v & 0xff));
    }
  const std::string path = write_png("gray16.png", 8, 4, 16, PNG_COLOR_TYPE_GRAY, samples);
  EXPECT_EQ(section(mask_geometry(path, extrusion(1e-6, 1e-6, 1, 0.5005))), channel);
}

TEST(Mask, ColourPaletteAndBinaryImages) {
  // RGB: pure red has luminance 0.2126 (Rec. 709), solid at 0.5; white is fluid.
  std::vector<png_byte> rgb, rgba;
  for (const auto& r : channel)
    for (char c : r) {
      for (png_byte v : c == '#' ? std::array<png_byte, 3>{255, 255, 255} : std::array<png_byte, 3>{255, 0, 0}) rgb.push_back(v);
      for (png_byte v : std::array<png_byte, 4>{255, 255, 255, static_cast<png_byte>(c == '#' ? 255 : 0)}) rgba.push_back(v);
    }
  const auto one_cell = extrusion(1e-6, 1e-6, 1);
  EXPECT_EQ(section(mask_geometry(write_png("rgb.png", 8, 4, 8, PNG_COLOR_TYPE_RGB, rgb), one_cell)), channel);
  // RGBA: transparent white composites onto black.
  EXPECT_EQ(section(mask_geometry(write_png("rgba.png", 8, 4, 8, PNG_COLOR_TYPE_RGB_ALPHA, rgba), one_cell)), channel);
  // 1-bit palette (black, white) and 1-bit gray: rows of 8 pixels in one byte each.
  const std::vector<png_byte> bits = {0x00, 0xff, 0xff, 0x00};
  EXPECT_EQ(section(mask_geometry(write_png("palette.png", 8, 4, 1, PNG_COLOR_TYPE_PALETTE, bits,
                                            {{0, 0, 0}, {255, 255, 255}}),
                                  one_cell)),
            channel);
  EXPECT_EQ(section(mask_geometry(write_png("binary.png", 8, 4, 1, PNG_COLOR_TYPE_GRAY, bits), one_cell)), channel);
}

// The message of the Error thrown by f, or "" if none.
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

TEST(Mask, RefusesNoFluid) {
  const std::string path = write_gray("black.png", {"....", "...."});
  const std::string msg = error_of([&] { mask_geometry(path, extrusion(1e-6, 1e-6, 2)); });
  EXPECT_NE(msg.find("no fluid"), std::string::npos) << msg;
}

TEST(Mask, RefusesAnInletNotConnectedToTheOutlet) {
  const std::vector<std::string> broken = {"####....", "........", "....####"};
  const std::string path = write_gray("broken.png", broken);
  const std::string msg = error_of([&] { mask_geometry(path, extrusion(1e-6, 1e-6, 2)); });
  EXPECT_NE(msg.find("no fluid path"), std::string::npos) << msg;
  EXPECT_NE(msg.find("fluid fraction 33.33 %"), std::string::npos) << msg;
  // Touching only at a corner is not a connection either.
  const std::string corner = write_gray("corner.png", {"####....", "....####"});
  EXPECT_NE(error_of([&] { mask_geometry(corner, extrusion(1e-6, 1e-6, 2)); }).find("no fluid path"), std::string::npos);
  const std::string closed_inlet = write_gray("closed_inlet.png", {".#######", "........"});
  EXPECT_NE(error_of([&] { mask_geometry(closed_inlet, extrusion(1e-6, 1e-6, 2)); }).find("left edge"), std::string::npos);
}

TEST(Mask, RefusesUnreadableFiles) {
  EXPECT_NE(error_of([] { read_mask_png(image_path("does_not_exist.png")); }).find("cannot open"), std::string::npos);
  const std::string text = image_path("text.png");
  std::ofstream(text) << "not an image\n";
  EXPECT_NE(error_of([&] { read_mask_png(text); }).find("not a PNG"), std::string::npos);
  // A valid signature followed by garbage, and a valid image cut in half.
  const std::string garbage = image_path("garbage.png");
  std::ofstream(garbage, std::ios::binary) << "\x89PNG\r\n\x1a\n" << std::string(64, 'x');
  EXPECT_NE(error_of([&] { read_mask_png(garbage); }).find("malformed"), std::string::npos);
  std::vector<std::string> big(64, std::string(64, '#'));
  big[10][7] = '.';
  const std::string whole = write_gray("whole.png", big);
  const auto size = std::filesystem::file_size(whole);
  std::filesystem::copy_file(whole, image_path("cut.png"), std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(image_path("cut.png"), size / 2);
  EXPECT_NE(error_of([&] { read_mask_png(image_path("cut.png")); }).find("malformed"), std::string::npos);
}

TEST(Mask, RefusesBadExtrusion) {
  const std::string path = write_gray("ok.png", channel);
  EXPECT_THROW(mask_geometry(path, extrusion(0, 1e-6, 2)), Error);
  EXPECT_THROW(mask_geometry(path, extrusion(1e-6, 1e-6, 0)), Error);
  EXPECT_THROW(mask_geometry(path, extrusion(1e-6, 1e-6, 2, 1.0)), Error);
  EXPECT_THROW(mask_geometry(path, extrusion(1e-6, 1e-4, 2)), Error);  // fewer than one cell
}

}  // namespace
}  // namespace plexus::fluid

namespace plexus::fluid {
namespace {

TEST(Mask, SyntheticPlexusIsAccepted) {
  // configs/geometry/plexus_synthetic.png: 800 x 200 px at 0.5 um (scripts/make_plexus_mask.py).
  MaskExtrusion e;
  e.pixel_size = 0.5e-6;
  e.dx = 1e-6;
  e.depth = 6;
  e.peak_velocity = 0.01;
  const Geometry g = mask_geometry(std::string(PLEXUS_SOURCE_DIR) + "/configs/geometry/plexus_synthetic.png", e);
  EXPECT_EQ(g.nx, 400);
  EXPECT_EQ(g.ny, 100);
  // The script reports 47.4 % fluid pixels; resampling to 1 um moves it by well under 1 %.
  EXPECT_NEAR(g.fluid_fraction(), 0.474, 0.01);
  EXPECT_GE(poiseuille_inlet_profile(g).openings, 2);
}

}  // namespace
}  // namespace plexus::fluid

// Mask image -> Geometry: PNG decoding (libpng), resampling, threshold, extrusion, checks.
#include "plexus/fluid/mask.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <memory>

#include "plexus/common/error.hpp"
#include "plexus/fluid/inlet.hpp"
#include "plexus/fluid/shapes.hpp"

namespace plexus::fluid {

namespace {

struct PngReader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  char message[256] = "";
  ~PngReader() { png_destroy_read_struct(&png, &info, nullptr); }
};

[[noreturn]] void on_png_error(png_structp png, png_const_charp message) {
  auto* reader = static_cast<PngReader*>(png_get_error_ptr(png));
  std::snprintf(reader->message, sizeof reader->message, "%s", message);
  std::longjmp(png_jmpbuf(png), 1);
}

void on_png_warning(png_structp, png_const_charp) {}

// Decodes into caller-owned buffers; false (with reader.message) on a libpng error. This frame
// holds no object with a destructor, so the longjmp of on_png_error skips nothing.
bool decode(std::FILE* file, PngReader& r, MaskImage& image, std::vector<png_byte>& bytes,
            std::vector<png_bytep>& rows) {
  if (setjmp(png_jmpbuf(r.png))) return false;
  png_init_io(r.png, file);
  png_set_sig_bytes(r.png, 8);
  png_read_info(r.png, r.info);
  const png_byte colour = png_get_color_type(r.png, r.info);
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(r.png);
  if (colour == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(r.png, r.info) < 8) png_set_expand_gray_1_2_4_to_8(r.png);
  if (png_get_valid(r.png, r.info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(r.png);
  if (colour == PNG_COLOR_TYPE_PALETTE || (colour & PNG_COLOR_MASK_COLOR)) png_set_rgb_to_gray_fixed(r.png, 1, -1, -1);
  png_read_update_info(r.png, r.info);

  image.width = static_cast<int>(png_get_image_width(r.png, r.info));
  image.height = static_cast<int>(png_get_image_height(r.png, r.info));
  const int channels = png_get_channels(r.png, r.info);  // 1 (gray) or 2 (gray, alpha)
  const bool wide = png_get_bit_depth(r.png, r.info) == 16;
  const std::size_t row_bytes = png_get_rowbytes(r.png, r.info);
  bytes.resize(row_bytes * image.height);
  rows.resize(image.height);
  for (int y = 0; y < image.height; ++y) rows[y] = bytes.data() + row_bytes * y;
  png_read_image(r.png, rows.data());
  png_read_end(r.png, nullptr);

  image.gray.resize(static_cast<std::size_t>(image.width) * image.height);
  const double full = wide ? 65535.0 : 255.0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const png_byte* px = rows[y] + static_cast<std::size_t>(x) * channels * (wide ? 2 : 1);
      auto sample = [&](int c) { return wide ? (px[2 * c] << 8 | px[2 * c + 1]) / full : px[c] / full; };
      image.gray[x + static_cast<std::size_t>(image.width) * y] = channels == 2 ? sample(0) * sample(1) : sample(0);
    }
  return true;
}

std::string percent(double fraction) {
  char s[32];
  std::snprintf(s, sizeof s, "%.2f %%", 100.0 * fraction);
  return s;
}

// Gray level at the centre of cell (i, j), lattice spacing dx, pixel size p (both m).
double sample_cell(const MaskImage& im, int i, int j, double dx, double p) {
  auto at = [&](int c, int r_from_bottom) {  // clamped at the image edges
    c = std::clamp(c, 0, im.width - 1);
    r_from_bottom = std::clamp(r_from_bottom, 0, im.height - 1);
    return im.gray[c + static_cast<std::size_t>(im.width) * (im.height - 1 - r_from_bottom)];
  };
  if (dx <= p) {
    const double u = (i + 0.5) * dx / p - 0.5, v = (j + 0.5) * dx / p - 0.5;  // in pixel-centre units
    const int c = static_cast<int>(std::floor(u)), r = static_cast<int>(std::floor(v));
    const double fu = u - c, fv = v - r;
    return (1 - fu) * (1 - fv) * at(c, r) + fu * (1 - fv) * at(c + 1, r) + (1 - fu) * fv * at(c, r + 1) +
           fu * fv * at(c + 1, r + 1);
  }
  // Pixel centres (c + 1/2) p in [i dx, (i + 1) dx).
  const int c0 = static_cast<int>(std::ceil(i * dx / p - 0.5)), c1 = static_cast<int>(std::ceil((i + 1) * dx / p - 0.5));
  const int r0 = static_cast<int>(std::ceil(j * dx / p - 0.5)), r1 = static_cast<int>(std::ceil((j + 1) * dx / p - 0.5));
  double sum = 0;
  int n = 0;
  for (int r = r0; r < std::max(r1, r0 + 1); ++r)
    for (int c = c0; c < std::max(c1, c0 + 1); ++c, ++n) sum += at(c, r);
  return sum / n;
}

}  // namespace

MaskImage read_mask_png(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file)
    throw Error("cannot open mask image '" + path + "'",
                "check the path (a relative path is taken from the working directory)");
  png_byte signature[8];
  if (std::fread(signature, 1, 8, file.get()) != 8 || png_sig_cmp(signature, 0, 8) != 0)
    throw Error("mask image '" + path + "' is not a PNG file", "convert the mask to PNG (8/16-bit gray, RGB or palette)");
  PngReader reader;
  reader.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &reader, on_png_error, on_png_warning);
  if (reader.png) reader.info = png_create_info_struct(reader.png);
  if (!reader.png || !reader.info) throw Error("libpng could not start reading '" + path + "'", "check free memory");
  MaskImage image;
  std::vector<png_byte> bytes;
  std::vector<png_bytep> rows;
  if (!decode(file.get(), reader, image, bytes, rows))
    throw Error("mask image '" + path + "' is malformed: " + reader.message,
                "re-export the image as a PNG; the file may be truncated or corrupt");
  return image;
}

Geometry mask_geometry(const MaskImage& image, const MaskExtrusion& e) {
  if (image.width <= 0 || image.height <= 0 ||
      image.gray.size() != static_cast<std::size_t>(image.width) * image.height)
    throw Error("mask image of " + std::to_string(image.width) + " x " + std::to_string(image.height) + " pixels with " +
                    std::to_string(image.gray.size()) + " values",
                "read the mask with read_mask_png");
  if (!(e.pixel_size > 0) || !(e.dx > 0) || e.depth <= 0)
    throw Error("mask extrusion with pixel size " + std::to_string(e.pixel_size) + " m, dx " + std::to_string(e.dx) +
                    " m, depth " + std::to_string(e.depth) + " cells",
                "give a positive pixel size and lattice spacing and a depth of at least one cell");
  if (!(e.threshold > 0 && e.threshold < 1))
    throw Error("mask threshold " + std::to_string(e.threshold) + " outside (0, 1)",
                "give the gray level in (0, 1) that separates fluid from solid");
  const double p = e.pixel_size;
  const int nx = static_cast<int>(std::lround(image.width * p / e.dx));
  const int ny = static_cast<int>(std::lround(image.height * p / e.dx));
  if (nx < 1 || ny < 1)
    throw Error("mask of " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                    " pixels resamples to fewer than one cell at dx = " + std::to_string(e.dx) + " m",
                "use a smaller lattice spacing dx or check the pixel size");

  Geometry g;
  g.nx = nx;
  g.ny = ny;
  g.nz = e.depth;
  g.dx = e.dx;
  g.origin = {0.5 * e.dx, 0.5 * e.dx, 0.5 * e.dx};
  g.face(Face::XMin).kind = BoundaryKind::VelocityInlet;
  g.face(Face::XMin).peak_velocity = e.peak_velocity;
  g.face(Face::XMax).kind = BoundaryKind::Outlet;
  const std::size_t plane = static_cast<std::size_t>(nx) * ny;
  std::vector<std::uint8_t> section(plane);
  std::size_t fluid = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double gray = sample_cell(image, i, j, e.dx, p);
      const bool is_fluid = e.fluid == FluidColour::Light ? gray > e.threshold : gray < e.threshold;
      section[i + static_cast<std::size_t>(nx) * j] = is_fluid ? 0 : 1;
      fluid += is_fluid;
    }
  g.solid.resize(plane * e.depth);
  for (int k = 0; k < e.depth; ++k) std::copy(section.begin(), section.end(), g.solid.begin() + plane * k);

  const std::string colour = e.fluid == FluidColour::Light ? "light" : "dark";
  const std::string setting = "threshold " + std::to_string(e.threshold) + ", fluid colour " + colour;
  const std::string fix = "check the threshold and the fluid colour (invert Light/Dark if the vessels are the other colour)";
  if (fluid == 0) throw Error("mask has no fluid cell (" + setting + ")", fix);
  const std::string fraction = "fluid fraction " + percent(double(fluid) / plane) + ", " + setting;
  auto column_has_fluid = [&](int i) {
    for (int j = 0; j < ny; ++j)
      if (!section[i + static_cast<std::size_t>(nx) * j]) return true;
    return false;
  };
  if (!column_has_fluid(0))
    throw Error("mask has no fluid on its left edge, the inlet (" + fraction + ")",
                fix + "; the flow enters at the left edge of the image");
  if (!column_has_fluid(nx - 1))
    throw Error("mask has no fluid on its right edge, the outlet (" + fraction + ")",
                fix + "; the flow leaves at the right edge of the image");
  if (!inlet_reaches_outlet(g))
    throw Error("no fluid path joins the inlet (left edge) to the outlet (right edge) of the mask (" + fraction + ")",
                fix + ", or close the gaps in the vessels (the connection test uses face neighbours, not diagonals)");
  check_faces(g);
  set_inlet_profile(g);
  return g;
}

Geometry mask_geometry(const std::string& png_path, const MaskExtrusion& extrusion) {
  return mask_geometry(read_mask_png(png_path), extrusion);
}

}  // namespace plexus::fluid

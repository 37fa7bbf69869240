// Domains from a 2-D mask image (e.g. a segmented microscopy frame of a vessel network),
// resampled to the lattice and extruded along z.
//
// Image columns run along x (flow from the left edge to the right edge), rows along y with the
// top row of the image at y = ny - 1. The box is [0, width p] x [0, height p] x [0, depth dx] for a
// pixel size p; cell (i, j, k) has its centre at ((i + 1/2) dx, (j + 1/2) dx, (k + 1/2) dx) from the
// image's bottom-left corner, which is Geometry::origin. Faces: XMin VelocityInlet (the profile of
// inlet.hpp), XMax Outlet, Wall at y and at z (top and bottom plates, halfway bounce-back).
#pragma once
#include <string>
#include <vector>

#include "plexus/fluid/geometry.hpp"

namespace plexus::fluid {

// A gray image: height rows of width values in [0, 1], row 0 at the top.
struct MaskImage {
  int width = 0, height = 0;
  std::vector<double> gray;
};

// Reads any PNG: 1/2/4/8/16-bit gray, palette, RGB or RGBA; colour becomes luminance
// (Rec. 709 weights, libpng's rgb_to_gray), alpha composites onto black.
// Throws plexus::Error for a missing, unreadable or malformed file.
MaskImage read_mask_png(const std::string& path);

enum class FluidColour {
  Light,  // gray > threshold is fluid (white vessels on a dark background)
  Dark,   // gray < threshold is fluid
};

struct MaskExtrusion {
  double pixel_size = 0;  // m per pixel
  double dx = 0;          // lattice spacing, m
  int depth = 0;          // cells along z between the two plates
  double threshold = 0.5;
  FluidColour fluid = FluidColour::Light;
  double peak_velocity = 0;  // of the inlet profile, lattice units
};

// Gray level of each cell centre: bilinear between pixel centres where dx <= pixel_size, else the
// mean of the pixels whose centres fall in the cell; then the threshold. nx = round(width p / dx),
// ny = round(height p / dx). Throws plexus::Error if no cell is fluid, if the inlet (x = 0) or the
// outlet (x = nx - 1) has no fluid, or if no fluid path joins them (shapes.hpp: inlet_reaches_outlet);
// the message gives the fluid fraction, the threshold and the colour.
Geometry mask_geometry(const MaskImage& image, const MaskExtrusion& extrusion);
Geometry mask_geometry(const std::string& png_path, const MaskExtrusion& extrusion);

}  // namespace plexus::fluid

#include "plexus/fluid/scene.hpp"

#include <cmath>
#include <sstream>

#include "plexus/fluid/inlet.hpp"
#include "plexus/fluid/mask.hpp"
#include "plexus/fluid/shapes.hpp"

namespace plexus::fluid {
namespace {

constexpr double cs = 0.57735026918962576;  // 1/sqrt(3)

void set_axis(FluidScene& s, ConfigNode& b, const std::string& axis, int lo_face,
              const std::vector<std::string>& options) {
  const std::string kind = b.choice_or(axis, options, "walls");
  FaceBoundary& lo = s.faces[lo_face];
  FaceBoundary& hi = s.faces[lo_face + 1];
  if (kind == "periodic") {
    lo.kind = hi.kind = BoundaryKind::Periodic;
  } else if (kind == "walls") {
    lo.kind = hi.kind = BoundaryKind::Wall;
  } else if (kind == "moving-walls") {
    lo.kind = hi.kind = BoundaryKind::MovingWall;
    const double u = s.units.velocity(s.wall_velocity);
    lo.wall_velocity = {-u, 0, 0};
    hi.wall_velocity = {u, 0, 0};
  } else if (kind == "inlet-outlet") {
    lo.kind = BoundaryKind::VelocityInlet;
    lo.peak_velocity = s.units.velocity(s.peak_velocity);
    hi.kind = BoundaryKind::Outlet;
  }
}

// [contact] walls, wall_range, wall_strength (contact.hpp). The default strength is the Stokes
// drag of a sphere of radius dx moving at the scene's characteristic speed U: with the
// kernel's hydrodynamic radius about 1.25 dx (validation-data.md section 9) it moves a lone node
// at about 0.8 U half-way into the range, far faster than any flow carries a node towards a wall,
// and its stiffness S / R keeps the explicit node update's margin near dx / (U dt).
// The cell_* keys are the membrane's; the coupler refuses unknown keys of the section.
void read_wall_contact(FluidScene& s, ConfigNode& root) {
  const double dx = s.units.dx();
  const double u = s.peak_velocity > 0 ? s.peak_velocity : s.wall_velocity;
  s.wall_range_si = dx;
  s.wall_strength_si = 6 * 3.14159265358979323846 * s.viscosity * dx * u;
  bool on = true;
  if (auto c = root.optional_table("contact")) {
    on = c->boolean_or("walls", true);
    s.wall_defaults = !c->has("wall_range") && !c->has("wall_strength");
    s.wall_range_si = c->quantity_or("wall_range", dim::length, s.wall_range_si);
    c->require_range("wall_range", s.wall_range_si, 0.05 * dx, 10 * dx,
                     "give a range between 0.05 and 10 lattice spacings, e.g. wall_range = \"1 um\" at dx = 1 um");
    s.wall_strength_si = c->quantity_or("wall_strength", dim::force, s.wall_strength_si);
    if (!(s.wall_strength_si >= 0) || !std::isfinite(s.wall_strength_si))
      c->fail("wall_strength", "must be a finite force of at least 0", "give e.g. wall_strength = \"2 pN\"");
    s.wall_gap_si = c->quantity_or("wall_gap", dim::length, 0.0);
    if (s.wall_gap_si != 0)
      c->require_range("wall_gap", s.wall_gap_si, 0.1 * dx, 3 * dx,
                       "give a gap between 0.1 and 3 lattice spacings, e.g. wall_gap = \"0.5 um\" at dx = 1 um, or 0 (off)");
  }
  if (!on) s.wall_strength_si = 0;
  s.wall_repulsion = {s.units.length(s.wall_range_si), s.units.force(s.wall_strength_si)};
  s.wall_gap = s.units.length(s.wall_gap_si);
}

}  // namespace

FluidScene read_fluid_scene(ConfigNode& root, const std::filesystem::path& scene_dir) {
  FluidScene s;
  ConfigNode fluid = root.table("fluid");
  s.params.lattice = fluid.choice_or("lattice", {"D3Q27", "D3Q19"}, "D3Q27") == "D3Q19" ? LatticeKind::D3Q19
                                                                                       : LatticeKind::D3Q27;
  s.params.collision = fluid.choice_or("collision", {"BGK", "TRT"}, "TRT") == "BGK" ? Collision::BGK : Collision::TRT;
  const std::string kernel = fluid.choice_or("ibm_kernel", {"cosine4", "peskin4", "roma3", "linear2"}, "cosine4");
  s.kernel = kernel == "cosine4"   ? DeltaKernel::Cosine4
             : kernel == "peskin4" ? DeltaKernel::Peskin4
             : kernel == "roma3"   ? DeltaKernel::Roma3
                                   : DeltaKernel::Linear2;
  s.density = fluid.quantity("density", dim::density);
  fluid.require_range("density", s.density, 1.0, 1e5, "give the plasma density, e.g. \"1025 kg/m^3\"");
  s.viscosity = fluid.quantity("viscosity", dim::dynamic_viscosity);
  fluid.require_range("viscosity", s.viscosity, 1e-6, 1e3, "give the dynamic viscosity, e.g. \"1.2 mPa*s\"");
  s.params.tau = fluid.number("tau");
  if (!(s.params.tau > 0.5))
    fluid.fail("tau", "tau = " + std::to_string(s.params.tau) + " is not above 1/2: the viscosity would be zero or negative",
               "choose tau > 0.5 (0.8-1 for BGK accuracy; TRT allows larger tau at low Reynolds number)");
  fluid.require_range("tau", s.params.tau, 0.5, 50.0, "choose tau between 0.5 and 50");
  if (fluid.has("spin_up")) s.spin_up = fluid.boolean_or("spin_up", false);
  if (fluid.has("spin_up_tau")) {
    s.spin_up_tau = fluid.number("spin_up_tau");
    fluid.require_range("spin_up_tau", *s.spin_up_tau, 0.51, 50.0,
                        "give the charging phase's tau, e.g. 0.6 (smaller charges faster, TRT keeps it accurate)");
  }
  s.params.mach_limit = fluid.number_or("mach_limit", 0.1);
  // MPI ranks `plexus run` starts the fluid on (docs/fluid.md, "Running the fluid on several ranks").
  s.ranks = static_cast<int>(fluid.integer_or("ranks", 1));
  if (s.ranks < 1 || s.ranks > 4096)
    fluid.fail("ranks", "ranks = " + std::to_string(s.ranks) + " is not between 1 and 4096",
               "give the number of MPI ranks of the fluid, e.g. ranks = 2 (1: one process)");
  fluid.require_range("mach_limit", s.params.mach_limit, 1e-6, 0.3, "keep Ma = u / c_s below 0.3 (0.1 is the usual limit)");

  ConfigNode domain = root.table("domain");
  const double dx = domain.quantity("dx", dim::length);
  domain.require_range("dx", dx, 1e-9, 1e-2, "give the lattice spacing, e.g. \"0.5 um\"");
  const double nu = s.viscosity / s.density;
  const double dt = (s.params.tau - 0.5) / 3.0 * dx * dx / nu;
  s.units = LatticeUnits(dx, dt, s.density);

  if (fluid.has("body_force")) {
    auto g = fluid.quantity_array("body_force", dim::force_density, 3);
    for (int d = 0; d < 3; ++d) s.params.body_force[d] = s.units.to_lattice(g[d], dim::force_density);
  }

  ConfigNode geometry = root.table("geometry");
  const std::string shape = geometry.choice("shape", {"box", "pillars", "mask"});
  s.shape = shape == "box" ? Shape::Box : shape == "pillars" ? Shape::Pillars : Shape::Mask;
  auto cells = [&](ConfigNode& node, const std::string& key, double length) {
    const double n = std::round(length / dx);
    if (n < 1 || n > 4096)
      node.fail(key, "gives " + std::to_string(n) + " lattice cells at dx = " + std::to_string(dx * 1e6) + " um",
                "each extent must be between 1 and 4096 cells: change the size or domain.dx");
    return static_cast<int>(n);
  };
  if (s.shape == Shape::Mask) {
    s.mask.image = scene_dir / geometry.string("image");
    s.mask.pixel_size = geometry.quantity("pixel_size", dim::length);
    s.mask.round = geometry.choice_or("construction", {"extrude", "round"}, "extrude") == "round";
    if (!s.mask.round || geometry.has("depth"))
      s.mask.depth = cells(geometry, "depth", geometry.quantity("depth", dim::length));
    // threshold: a gray level, or "otsu" (a string, where number() refuses).
    const std::string threshold_fix = "give the gray level between 0 and 1 (threshold = 0.5) or threshold = \"otsu\"";
    if (geometry.has("threshold")) {
      try {
        s.mask.threshold = geometry.number("threshold");
      } catch (const ConfigError&) {
        if (geometry.string("threshold") != "otsu")
          geometry.fail("threshold", "is neither a gray level nor \"otsu\"", threshold_fix);
        s.mask.otsu = true;
      }
      if (!s.mask.otsu) geometry.require_range("threshold", s.mask.threshold, 0.0, 1.0, threshold_fix);
    }
    s.mask.fluid_is_light = geometry.choice_or("fluid", {"light", "dark"}, "light") == "light";
    auto area = [&](const std::string& key, double fallback) {
      const double a = geometry.quantity_or(key, dim::area, fallback);
      if (!(a >= 0) || !std::isfinite(a))
        geometry.fail(key, "must be a finite area of at least 0", "give e.g. " + key + " = \"2 um^2\" (0 turns it off)");
      return a;
    };
    s.mask.min_pillar_area = area("min_pillar_area", s.mask.min_pillar_area);
    s.mask.min_vessel_area = area("min_vessel_area", s.mask.min_vessel_area);
    if (!std::filesystem::exists(s.mask.image))
      geometry.fail("image", "file '" + s.mask.image.string() + "' does not exist",
                    "give the PNG path relative to the scene file");
  } else {
    auto size = domain.quantity_array("size", dim::length, 3);
    s.nx = cells(domain, "size", size[0]);
    s.ny = cells(domain, "size", size[1]);
    s.nz = cells(domain, "size", size[2]);
    if (s.shape == Shape::Pillars) {
      auto pillars = geometry.table_array("pillars");
      if (pillars.empty()) geometry.fail("pillars", "no pillars given", "add [[geometry.pillars]] sections or use shape = \"box\"");
      for (auto& p : pillars) {
        auto c = p.quantity_array("center", dim::length, 2);
        const double r = p.quantity("radius", dim::length);
        if (!(r > 0)) p.fail("radius", "must be positive", "give the pillar radius, e.g. \"3 um\"");
        // Physical coordinates start at the wall: node i sits at (i + 1/2) dx (Geometry::origin).
        s.pillars.push_back({s.units.length(c[0]) - 0.5, s.units.length(c[1]) - 0.5, s.units.length(r)});
        p.finish();
      }
    }
  }
  geometry.finish();
  domain.finish();

  ConfigNode boundaries = root.table("boundaries");
  s.peak_velocity = boundaries.quantity_or("peak_velocity", dim::velocity, 0.0);
  s.wall_velocity = boundaries.quantity_or("wall_velocity", dim::velocity, 0.0);
  set_axis(s, boundaries, "x", 0, {"inlet-outlet", "periodic", "walls", "moving-walls"});
  set_axis(s, boundaries, "y", 2, {"periodic", "walls", "moving-walls"});
  set_axis(s, boundaries, "z", 4, {"periodic", "walls", "moving-walls"});
  const bool inlet = s.faces[0].kind == BoundaryKind::VelocityInlet;
  bool moving = false;
  for (auto& f : s.faces) moving |= f.kind == BoundaryKind::MovingWall;
  if (inlet && !(s.peak_velocity > 0))
    boundaries.fail("peak_velocity", "x = \"inlet-outlet\" needs a positive inlet peak velocity",
                    "add peak_velocity = \"60 um/s\" to [boundaries]");
  if (!inlet && s.peak_velocity != 0)
    boundaries.fail("peak_velocity", "given but there is no inlet", "set x = \"inlet-outlet\" or remove peak_velocity");
  if (moving && !(s.wall_velocity > 0))
    boundaries.fail("wall_velocity", "moving walls need a positive wall velocity", "add wall_velocity = \"100 um/s\"");
  if (!moving && s.wall_velocity != 0)
    boundaries.fail("wall_velocity", "given but no axis has moving walls", "set an axis to \"moving-walls\" or remove it");
  boundaries.finish();

  const FluidReport r = report(s);
  if (r.mach > s.params.mach_limit) {
    std::ostringstream m;
    m << "the characteristic velocity is " << r.velocity_lattice << " in lattice units, Ma = " << r.mach
      << " above fluid.mach_limit = " << s.params.mach_limit;
    boundaries.fail(inlet ? "peak_velocity" : "wall_velocity", m.str(),
                    "lower the velocity, refine domain.dx, or lower fluid.tau (each lowers u dt/dx)");
  }
  fluid.finish();
  read_wall_contact(s, root);
  return s;
}

FluidReport report(const FluidScene& s, const Geometry* g) {
  FluidReport r{};
  r.dx = s.units.dx();
  r.dt = s.units.dt();
  r.rho = s.units.rho();
  r.tau = s.params.tau;
  r.nu_lattice = (s.params.tau - 0.5) / 3.0;
  const double u = s.peak_velocity > 0 ? s.peak_velocity : s.wall_velocity;
  r.velocity_lattice = s.units.velocity(u);
  r.mach = r.velocity_lattice / cs;
  // Characteristic length: the smallest wall-bounded extent across the flow (x), i.e. the gap
  // between plates or moving walls; the whole y extent if y and z are both periodic.
  const int ny = (s.shape == Shape::Mask && g) ? g->ny : s.ny;
  const int nz = (s.shape == Shape::Mask && g) ? g->nz : s.nz;
  int across = 0;
  if (s.faces[2].kind != BoundaryKind::Periodic) across = ny;
  if (s.faces[4].kind != BoundaryKind::Periodic && (across == 0 || nz < across)) across = nz;
  if (across == 0) across = ny;
  r.length = across * r.dx;
  r.reynolds = u * r.length * s.density / s.viscosity;
  r.wall_range = s.wall_range_si;
  r.wall_strength = s.wall_strength_si;
  if (g) {
    r.cells = g->cell_count();
    r.fluid_cells = g->fluid_count();
  }
  return r;
}

std::string format_report(const FluidReport& r) {
  std::ostringstream o;
  o.precision(4);
  o << "fluid: dx = " << r.dx << " m, dt = " << r.dt << " s, rho = " << r.rho << " kg/m^3 (scale factors)\n"
    << "       tau = " << r.tau << ", nu = " << r.nu_lattice << " (lattice), u = " << r.velocity_lattice
    << " (lattice)\n"
    << "       Re = " << r.reynolds << " (L = " << r.length * 1e6 << " um), Ma = " << r.mach << "\n";
  if (r.cells)
    o << "       lattice " << r.cells << " cells, " << r.fluid_cells << " fluid (" << 100.0 * r.fluid_cells / r.cells
      << " % fluid fraction)\n";
  return o.str();
}

}  // namespace plexus::fluid

namespace plexus::fluid {

Geometry build_geometry(const FluidScene& s, MaskSegmentation* segmentation) {
  Geometry g;
  if (s.shape == Shape::Mask) {
    MaskExtrusion e;
    e.pixel_size = s.mask.pixel_size;
    e.dx = s.units.dx();
    e.depth = s.mask.depth;
    e.threshold = s.mask.threshold;
    e.otsu = s.mask.otsu;
    e.fluid = s.mask.fluid_is_light ? FluidColour::Light : FluidColour::Dark;
    e.min_pillar_area = s.mask.min_pillar_area;
    e.min_vessel_area = s.mask.min_vessel_area;
    e.construction = s.mask.round ? Construction::Round : Construction::Extrude;
    e.peak_velocity = s.faces[0].peak_velocity;
    g = mask_geometry(s.mask.image.string(), e, segmentation);
  } else {
    std::vector<Pillar> pillars;
    for (const auto& p : s.pillars) pillars.push_back({p.x, p.y, p.radius});
    g = s.shape == Shape::Box ? closed_box({s.nx, s.ny, s.nz})
                              : pillar_channel({s.nx, s.ny, s.nz}, pillars,
                                               s.faces[2].kind == BoundaryKind::Periodic, periodic_ends());
  }
  // The scene's boundaries replace the generator's defaults (a mask keeps its inlet, outlet and walls
  // unless the scene says otherwise).
  g.faces = s.faces;
  g.dx = s.units.dx();
  if (s.shape != Shape::Mask) g.origin = {0.5 * g.dx, 0.5 * g.dx, 0.5 * g.dx};
  check_faces(g);
  set_inlet_profile(g);
  if (s.faces[0].kind == BoundaryKind::VelocityInlet && !inlet_reaches_outlet(g))
    throw Error("no fluid path joins the inlet (x = 0) to the outlet (x = " + std::to_string(g.nx - 1) + ")",
                "open a passage between the left and right edges of the geometry (move or shrink the pillars, "
                "or check the mask threshold and fluid colour)");
  return g;
}

}  // namespace plexus::fluid

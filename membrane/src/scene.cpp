#include "plexus/membrane/scene.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

#include "plexus/membrane/dynamics.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/mesh_io.hpp"
#include "plexus/membrane/topology.hpp"

namespace plexus::membrane {
namespace {

// [contact] cells, cell_range, cell_strength (contact.hpp). Default range: the mean edge length,
// the gap between nodes that another membrane's node must not slip through; default strength:
// Gs R, the force that strains the membrane by order one over the range, so that contact stiffens
// with the membrane and its relaxation time stays that of the shear term.
void read_cell_contact(MembraneScene& s, ConfigNode& root) {
  double range = 0;
  if (!s.cells.empty()) {
    const Mesh& mesh = s.cells.front().mesh;
    range = make_membrane(mesh, build_topology(mesh), s.moduli).reference.mean_edge_length;
  }
  bool on = true;
  if (auto c = root.optional_table("contact")) {
    on = c->boolean_or("cells", true);
    s.cell_repulsion_defaults = !c->has("cell_range") && !c->has("cell_strength");
    range = c->quantity_or("cell_range", dim::length, range);
    if (c->has("cell_range"))
      c->require_range("cell_range", range, 1e-9, 1e-5, "give a range of the order of the mesh's edge length, e.g. \"0.5 um\"");
    s.cell_repulsion.strength = c->quantity_or("cell_strength", dim::force, shear_modulus(s.moduli) * range);
    if (!(s.cell_repulsion.strength >= 0) || !std::isfinite(s.cell_repulsion.strength))
      c->fail("cell_strength", "must be a finite force of at least 0", "give e.g. cell_strength = \"5 pN\"");
  } else {
    s.cell_repulsion.strength = shear_modulus(s.moduli) * range;
  }
  s.cell_repulsion.range = range;
  if (!on) s.cell_repulsion.strength = 0;
}

}  // namespace

MembraneScene read_membrane_scene(ConfigNode& root, const std::filesystem::path& scene_dir) {
  MembraneScene s;
  ConfigNode m = root.table("membrane");
  s.parameter_set = m.choice_or("parameters", {"human", "seed", "custom"}, "human");
  s.moduli = s.parameter_set == "seed" ? seed_moduli() : s.parameter_set == "human" ? human_rbc_moduli() : Moduli{};
  const std::string law = m.choice_or("law", {"skalak", "neo-hookean"}, "skalak");
  s.moduli.shear_law = law == "skalak" ? ShearLaw::skalak : ShearLaw::neo_hookean;
  if (s.moduli.shear_law == ShearLaw::neo_hookean) s.moduli.ka = 0;
  s.moduli.ks = m.quantity_or("ks", dim::tension, s.moduli.ks);
  s.moduli.ka = m.quantity_or("ka", dim::tension, s.moduli.ka);
  s.moduli.volume = m.quantity_or("volume", dim::tension, s.moduli.volume);
  s.moduli.local_area = m.quantity_or("local_area", dim::tension, s.moduli.local_area);
  s.moduli.global_area = m.quantity_or("global_area", dim::tension, s.moduli.global_area);
  s.moduli.bending = m.quantity_or("bending", dim::energy, s.moduli.bending);
  // The implicit update's step mobility needs the fluid's density, kernel and dx (the coupler sends
  // [fluid] and [domain] to the membrane read-only for this).
  if (m.choice_or("update", {"explicit", "implicit"}, "explicit") == "implicit") {
    if (!root.has("fluid") || !root.has("domain"))
      m.fail("update", "the implicit update needs the fluid's density, kernel and lattice spacing",
             "keep update = \"explicit\" in a membrane-only scene");
    ConfigNode fluid = root.table("fluid");
    s.implicit.density = fluid.quantity_or("density", dim::density, 1025.0);
    const std::string kernel = fluid.choice_or("ibm_kernel", {"cosine4", "peskin4", "roma3", "linear2"}, "cosine4");
    s.implicit.kernel = kernel == "peskin4" ? DeltaKernel::Peskin4
                        : kernel == "roma3" ? DeltaKernel::Roma3
                        : kernel == "linear2" ? DeltaKernel::Linear2
                                              : DeltaKernel::Cosine4;
    s.implicit.dx = root.table("domain").quantity("dx", dim::length);
    s.implicit.step_response = m.number_or("step_response", 1.0);
    m.require_range("step_response", s.implicit.step_response, 0.1, 10.0,
                    "give beta of the fluid's step response (membrane/mobility.hpp), about 1");
  }
  try {
    check_moduli(s.moduli);
  } catch (const Error& e) {
    m.fail("ks", e.what(), e.fix());
  }
  m.finish();

  for (ConfigNode& c : root.table_array("cells")) {
    CellSpec cell;
    cell.shape = c.choice("shape", {"sphere", "human", "zebrafish", "file"});
    const auto subdivisions = c.integer_or("subdivisions", 3);
    c.require_range("subdivisions", double(subdivisions), 1, 6, "use 2 (162 nodes) to 5 (10242 nodes)");
    const int sub = static_cast<int>(subdivisions);
    if (cell.shape == "sphere") {
      const double r = c.quantity("radius", dim::length);
      c.require_range("radius", r, 1e-8, 1e-3, "give the radius, e.g. \"4 um\"");
      cell.mesh = icosphere(sub, r);
    } else if (cell.shape == "human") {
      cell.mesh = evans_fung_rbc(sub);
    } else if (cell.shape == "zebrafish") {
      const double a = c.quantity_or("long_axis", dim::length, assumed_zebrafish_rbc_long_axis);
      const double b = c.quantity_or("short_axis", dim::length, assumed_zebrafish_rbc_short_axis);
      const double t = c.quantity_or("thickness", dim::length, assumed_zebrafish_rbc_thickness);
      if (!(a >= b && b >= t && t > 0))
        c.fail("long_axis", "the axes must satisfy long_axis >= short_axis >= thickness > 0",
               "check the three zebrafish RBC dimensions");
      cell.mesh = zebrafish_rbc(sub, a, b, t);
    } else {
      const auto path = scene_dir / c.string("mesh");
      try {
        cell.mesh = read_mesh(path);
      } catch (const Error& e) {
        c.fail("mesh", e.what(), e.fix());
      }
      const double scale = c.number_or("scale", 1.0);
      transform(cell.mesh, Eigen::Matrix3d::Identity(), Vec3::Zero(), scale);
    }
    auto center = c.quantity_array("center", dim::length, 3);
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    if (c.has("rotation")) {
      auto angles = c.quantity_array("rotation", dim::none, 3);
      rotation = (Eigen::AngleAxisd(angles[2], Vec3::UnitZ()) * Eigen::AngleAxisd(angles[1], Vec3::UnitY()) *
                  Eigen::AngleAxisd(angles[0], Vec3::UnitX()))
                     .toRotationMatrix();
    }
    transform(cell.mesh, rotation, Vec3(center[0], center[1], center[2]));
    try {
      build_topology(cell.mesh);
    } catch (const Error& e) {
      c.fail("shape", e.what(), e.fix());
    }
    c.finish();
    s.cells.push_back(std::move(cell));
  }
  if (auto loads = root.optional_table("loads")) {
    loads->choice("kind", {"tweezers"});
    TweezersLoads t;
    t.forces = loads->quantity_array("forces", dim::force, 0);
    for (std::size_t i = 0; i < t.forces.size(); ++i)
      if (t.forces[i] < 0) loads->fail("forces", "force " + std::to_string(i) + " is negative", "give stretching forces >= 0");
    if (t.forces.empty()) loads->fail("forces", "no force given", "list the stretching forces, e.g. [\"0 pN\", \"30 pN\"]");
    t.end_fraction = loads->number_or("end_fraction", t.end_fraction);
    loads->require_range("end_fraction", t.end_fraction, 1e-3, 0.49, "the usual share is 0.02 (2 % of the nodes at each end)");
    loads->finish();
    s.loads = t;
  }
  read_cell_contact(s, root);
  if (s.loads && root.has("fluid"))
    root.fail("loads", "external loads are for membrane-only scenes", "remove [loads] or the fluid sections");
  return s;
}

std::string format_report(const MembraneScene& s, double viscosity, double dt) {
  std::ostringstream o;
  o.precision(3);
  std::size_t nodes = 0;
  for (const auto& c : s.cells) nodes += static_cast<std::size_t>(c.mesh.vertices.cols());
  o << "membrane: " << s.cells.size() << " cells, " << nodes << " nodes, parameters \"" << s.parameter_set
    << "\", Gs = " << shear_modulus(s.moduli) << " N/m, K = " << area_modulus(s.moduli) << " N/m\n";
  if (!s.cells.empty()) {
    const Mesh& mesh = s.cells.front().mesh;
    const StabilityMargins m = stability_margins(make_membrane(mesh, build_topology(mesh), s.moduli), viscosity, dt);
    o << "          relaxation time / dt: shear " << m.shear << ", area " << m.area << ", bending " << m.bending
      << " (smallest " << m.smallest() << "; the explicit limit is the step number below)\n";
  }
  if (s.cells.size() > 1) {
    if (s.cell_repulsion.strength > 0)
      o << "          cell-cell repulsion within " << s.cell_repulsion.range * 1e6 << " um, strength "
        << s.cell_repulsion.strength * 1e12 << " pN" << (s.cell_repulsion_defaults ? " (defaults: edge length, Gs R)" : "")
        << "\n";
    else
      o << "          cell-cell repulsion off\n";
  }
  return o.str();
}

}  // namespace plexus::membrane

// The reference state and the total membrane force (seed eq. 12).
#include <cmath>
#include <string>

#include "element_forces.hpp"
#include "plexus/common/error.hpp"

namespace plexus::membrane {

namespace {

void check_positions(const Membrane& membrane, const Positions& x) {
  if (x.cols() != membrane.reference.vertex_count) {
    throw Error("membrane positions have " + std::to_string(x.cols()) + " nodes, the reference mesh has " +
                    std::to_string(membrane.reference.vertex_count),
                "pass the positions of the cell the membrane was built from (one column per node)");
  }
}

TriangleReference triangle_reference(const Mesh& mesh, int index) {
  const std::array<int, 3>& v = mesh.triangles[index];
  const Vec3 e1 = mesh.vertices.col(v[1]) - mesh.vertices.col(v[0]);
  const Vec3 e2 = mesh.vertices.col(v[2]) - mesh.vertices.col(v[0]);
  const double a = e1.dot(e1), b = e1.dot(e2), c = e2.dot(e2);
  const double det = a * c - b * b;  // (2 A0)^2
  const double area = 0.5 * std::sqrt(det);  // as the area terms measure A_t
  if (!(area > 1e-12 * (a + c))) {
    throw Error("reference triangle " + std::to_string(index) + " (nodes " + std::to_string(v[0]) + ", " +
                    std::to_string(v[1]) + ", " + std::to_string(v[2]) + ") has zero area",
                "remove degenerate triangles from the reference mesh (check the generator or the mesh file)");
  }
  return {v, c / det, -b / det, a / det, 1 / det, area};
}

void add_triangles(const Mesh& reference, ReferenceState& ref) {
  if (reference.triangle_count() == 0) {
    throw Error("the reference mesh has no triangles", "build the membrane from a generated or loaded cell mesh");
  }
  ref.vertex_count = reference.vertex_count();
  double edge_length_sum = 0;
  ref.triangles.reserve(reference.triangles.size());
  for (int t = 0; t < reference.triangle_count(); ++t) {
    for (int v : reference.triangles[t]) {
      if (v < 0 || v >= ref.vertex_count) {
        throw Error("reference triangle " + std::to_string(t) + " names node " + std::to_string(v) + " of " +
                        std::to_string(ref.vertex_count),
                    "build the membrane from a mesh whose triangles index its own vertices");
      }
    }
    ref.triangles.push_back(triangle_reference(reference, t));
    ref.area += ref.triangles.back().area;
    const std::array<int, 3>& v = reference.triangles[t];
    for (int k = 0; k < 3; ++k) {
      edge_length_sum += (reference.vertices.col(v[(k + 1) % 3]) - reference.vertices.col(v[k])).norm();
    }
  }
  // On a closed mesh every edge is counted twice, so this is the exact mean edge length.
  ref.mean_edge_length = edge_length_sum / (3.0 * reference.triangle_count());
}

}  // namespace

Membrane make_sheet(const Mesh& patch, const Moduli& moduli) {
  check_moduli(moduli);
  if (moduli.volume != 0 || moduli.global_area != 0 || moduli.bending != 0) {
    throw Error("an open membrane patch has no enclosed volume, global area target or closed hinges, but "
                "volume, global_area or bending moduli are non-zero",
                "set volume = global_area = bending = 0 for a sheet, or build a closed cell with make_membrane");
  }
  Membrane membrane;
  membrane.moduli = moduli;
  add_triangles(patch, membrane.reference);
  return membrane;
}

Membrane make_membrane(const Mesh& reference, const Topology& topology, const Moduli& moduli) {
  check_moduli(moduli);
  Membrane membrane;
  membrane.moduli = moduli;
  ReferenceState& ref = membrane.reference;
  add_triangles(reference, ref);
  const int triangle_count = reference.triangle_count();
  if (triangle_count < 4 || 2 * topology.edges.size() != 3 * reference.triangles.size()) {
    throw Error("the topology has " + std::to_string(topology.edges.size()) + " edges for " +
                    std::to_string(triangle_count) + " triangles; a closed mesh has 3/2 edges per triangle",
                "build the topology from this mesh with build_topology(mesh)");
  }
  ref.hinges.reserve(topology.edges.size());
  for (const Edge& e : topology.edges) {
    for (int v : {e.v0, e.v1, e.opposite0, e.opposite1}) {
      if (v < 0 || v >= ref.vertex_count) {
        throw Error("topology edge (" + std::to_string(e.v0) + ", " + std::to_string(e.v1) + ") names node " +
                        std::to_string(v) + " of " + std::to_string(ref.vertex_count),
                    "build the topology from this mesh with build_topology(mesh)");
      }
    }
    ref.hinges.push_back({e.v0, e.v1, e.opposite0, e.opposite1, 1, 0});
    const DihedralAngle angle = dihedral_angle(ref.hinges.back(), reference.vertices);
    ref.hinges.back().cos_angle = angle.cos_theta;
    ref.hinges.back().sin_angle = angle.sin_theta;
  }
  ref.volume = enclosed_volume(membrane, reference.vertices);
  if (!(ref.volume > 0)) {
    throw Error("the reference mesh encloses a volume of " + std::to_string(ref.volume) + " m^3 (not positive)",
                "orient every triangle counter-clockwise seen from outside (normals pointing out)");
  }
  return membrane;
}

MembraneEnergy membrane_energy(const Membrane& membrane, const Positions& x) {
  check_positions(membrane, x);
  const Moduli& m = membrane.moduli;
  MembraneEnergy e;
  e.shear = shear_energy(membrane, x);
  if (m.volume > 0) e.volume = volume_energy(membrane, x);
  if (m.local_area > 0) e.local_area = local_area_energy(membrane, x);
  if (m.global_area > 0) e.global_area = global_area_energy(membrane, x);
  if (m.bending > 0) e.bending = bending_energy(membrane, x);
  return e;
}

// The fused evaluation: a light pass for the totals V and A (only if the volume or global-area
// term is on), one pass over the triangles for shear, local and global area and volume together,
// one pass over the hinges for bending.
MembraneEnergy membrane_forces(const Membrane& membrane, const Positions& x, Positions& forces) {
  check_positions(membrane, x);
  if (forces.cols() != x.cols()) forces.resize(3, x.cols());
  forces.setZero();
  const Moduli& m = membrane.moduli;
  const ReferenceState& ref = membrane.reference;
  const bool area = m.local_area > 0 || m.global_area > 0, volume = m.volume > 0;
  MembraneEnergy e;
  detail::TriangleCoefficients k;
  if (volume || m.global_area > 0) {
    const detail::SurfaceTotals totals = detail::surface_totals(membrane, x.data());
    const double volume_strain = (totals.volume - ref.volume) / ref.volume, da = totals.area - ref.area;
    e.volume = 0.5 * m.volume * ref.area * volume_strain * volume_strain;
    e.global_area = 0.5 * m.global_area * da * da / ref.area;
    k.volume = m.volume * ref.area * volume_strain / ref.volume / 6;
    k.global_area = m.global_area * da / ref.area;
    k.origin = x.col(0);
  }
  k.local_area = m.local_area;
  const double* xp = x.data();
  double* fp = forces.data();
  const detail::TriangleEnergies t =
      area && volume ? detail::triangle_terms<true, true, true, true>(membrane, xp, fp, k)
      : area         ? detail::triangle_terms<true, true, false, true>(membrane, xp, fp, k)
      : volume       ? detail::triangle_terms<true, false, true, true>(membrane, xp, fp, k)
                     : detail::triangle_terms<true, false, false, true>(membrane, xp, fp, k);
  e.shear = t.shear;
  e.local_area = 0.5 * m.local_area * t.local_area_sum;
  if (m.bending > 0) e.bending = add_bending_forces(membrane, x, forces);
  return e;
}

}  // namespace plexus::membrane

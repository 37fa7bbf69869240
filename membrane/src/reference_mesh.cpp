#include "plexus/membrane/reference_mesh.hpp"

#include <cstdio>
#include <sstream>

#include "plexus/membrane/mesh_io.hpp"

namespace plexus::membrane {

std::string reference_mesh_name(std::size_t cell) { return "reference_meshes/cell_" + std::to_string(cell) + ".ply"; }

std::string reference_mesh_text(const Mesh& mesh) {
  std::ostringstream out;
  write_ply(mesh, out);
  return out.str();
}

Mesh parse_reference_mesh(std::span<const std::byte> bytes, const std::string& name) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  return read_ply(in, "the attachment " + name);
}

std::string reference_mesh_mismatch(const Mesh& attached, const Mesh& described, double tolerance) {
  if (attached.vertex_count() != described.vertex_count())
    return "it has " + std::to_string(attached.vertex_count()) + " nodes, the cell of the config " +
           std::to_string(described.vertex_count());
  if (attached.triangle_count() != described.triangle_count())
    return "it has " + std::to_string(attached.triangle_count()) + " triangles, the cell of the config " +
           std::to_string(described.triangle_count());
  for (int t = 0; t < attached.triangle_count(); ++t)
    if (attached.triangles[static_cast<std::size_t>(t)] != described.triangles[static_cast<std::size_t>(t)])
      return "its triangle " + std::to_string(t) + " joins other nodes than the config's (another node order)";
  for (int v = 0; v < attached.vertex_count(); ++v) {
    const double d = (attached.vertices.col(v) - described.vertices.col(v)).norm();
    if (!(d <= tolerance)) {
      char text[160];
      std::snprintf(text, sizeof text, "its node %d is %.3g m from the config's (more than %.3g m)", v, d, tolerance);
      return text;
    }
  }
  return "";
}

}  // namespace plexus::membrane

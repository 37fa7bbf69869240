// The reference meshes of a membrane participant's cells, sent by the coupler as WELCOME
// attachments (docs/protocol.md 4.1.2): one ASCII PLY file per cell, named
// reference_meshes/cell_<i>.ply, in the form write_ply() gives it: node positions in m (shortest
// text that reads back to the same double, so the round trip is exact), triangles as 0-based node
// indices counter-clockwise seen from outside. The node order of the file is the node order of the
// cell's arrays on the wire. `plexus run` writes these files into the run directory from the
// scene's [[cells]] (the coupler knows no mechanics and attaches the files it finds there).
#pragma once
#include <cstddef>
#include <span>
#include <string>

#include "plexus/membrane/mesh.hpp"

namespace plexus::membrane {

// "reference_meshes/cell_0.ply": the attachment name (and the path in the run directory).
std::string reference_mesh_name(std::size_t cell);
// The file's text (write_ply).
std::string reference_mesh_text(const Mesh& mesh);
// Parses an attachment: a PLY file holding a closed, manifold, outward-oriented triangle mesh of
// finite nodes. Throws plexus::Error naming `name` and the fault (truncated, index out of range,
// inward, ...).
Mesh parse_reference_mesh(std::span<const std::byte> bytes, const std::string& name);
// Where an attached mesh differs from the mesh the config describes: "" when they have the same
// node count and triangles and every node lies within `tolerance` (m) of its own; else the first
// difference ("node 12 is 3.1e-07 m from ...").
std::string reference_mesh_mismatch(const Mesh& attached, const Mesh& described, double tolerance);

}  // namespace plexus::membrane

// Membrane meshes on disk: PLY (ASCII read and write, binary little-endian read) and OFF.
// Coordinates are taken as they are (the scene scales and places the cell: see transform()).
// Every mesh read is checked with build_topology(): a file that is truncated, has non-triangular
// faces, or holds a mesh that is not closed, not manifold or not consistently outward oriented is
// refused with a plexus::Error naming the file and the fault.
#pragma once
#include <filesystem>
#include <iosfwd>
#include <string>

#include "plexus/membrane/mesh.hpp"

namespace plexus::membrane {

// By extension: .ply or .off (any case).
Mesh read_mesh(const std::filesystem::path& path);
// By extension: .ply (ASCII) or .off. Coordinates are written in the shortest form that reads
// back to the same double, so a write/read round trip is exact.
void write_mesh(const Mesh& mesh, const std::filesystem::path& path);

// `source` names the input in error messages (usually the file name).
Mesh read_ply(std::istream& in, const std::string& source);
Mesh read_off(std::istream& in, const std::string& source);
void write_ply(const Mesh& mesh, std::ostream& out);
void write_off(const Mesh& mesh, std::ostream& out);

}  // namespace plexus::membrane

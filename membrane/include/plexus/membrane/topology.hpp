// Connectivity of a closed, orientable triangle mesh, built once per cell and checked on the way.
#pragma once
#include "plexus/membrane/mesh.hpp"

namespace plexus::membrane {

// Edges (each with v0 < v1; t0 traverses v0 -> v1, t1 traverses v1 -> v0) and, for each vertex,
// its neighbours in counter-clockwise order seen from outside (the one-ring, starting anywhere).
//
// Throws plexus::Error, naming the vertex, edge or triangle, if the mesh is not a closed
// two-manifold with consistent outward orientation: an index out of range, a degenerate triangle
// (repeated vertex or zero area), an edge with one triangle (a hole), an edge with more than two
// triangles, an edge traversed twice in the same direction (a flipped triangle), a vertex whose
// triangles do not form a single fan (two surfaces touching at a point), a vertex used by no
// triangle, or a negative enclosed volume (every triangle clockwise seen from outside).
Topology build_topology(const Mesh& mesh);

// Number of neighbours of vertex i (the valence): 5 or 6 on an icosphere.
inline int valence(const Topology& topology, int i) {
  return topology.neighbour_offsets[i + 1] - topology.neighbour_offsets[i];
}

}  // namespace plexus::membrane

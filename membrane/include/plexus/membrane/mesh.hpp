// Closed triangle meshes of cell membranes and the connectivity the forces need.
// Lengths are in metres (SI) everywhere in the membrane library.
#pragma once
#include <array>
#include <vector>

#include <Eigen/Dense>  // Core + Geometry (cross) + LU (determinant), used by every membrane file

namespace plexus::membrane {

using Vec3 = Eigen::Vector3d;
using Positions = Eigen::Matrix3Xd;  // column i = node i; contiguous x,y,z per node (the wire layout)

struct Mesh {
  Positions vertices;
  // Vertex indices, counter-clockwise seen from outside: normals (v1-v0)x(v2-v0) point outward.
  std::vector<std::array<int, 3>> triangles;
  int vertex_count() const { return static_cast<int>(vertices.cols()); }
  int triangle_count() const { return static_cast<int>(triangles.size()); }
};

// One undirected edge with the two triangles that share it.
// Triangle t0 traverses the edge as v0 -> v1, t1 as v1 -> v0; opposite0/1 are their third vertices.
struct Edge {
  int v0, v1;
  int t0, t1;
  int opposite0, opposite1;
};

struct Topology {
  std::vector<Edge> edges;
  // Neighbours of each vertex (vertex_neighbours[i] ... in CSR form: offsets has n+1 entries).
  std::vector<int> neighbour_offsets;
  std::vector<int> neighbours;
};

}  // namespace plexus::membrane

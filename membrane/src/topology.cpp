#include "plexus/membrane/topology.hpp"

#include <algorithm>
#include <string>

#include <Eigen/Geometry>

#include "plexus/common/error.hpp"

namespace plexus::membrane {
namespace {

const char* const kFixMesh =
    "give a closed, two-manifold triangle mesh with every triangle counter-clockwise seen from "
    "outside (repair it e.g. in MeshLab: Filters > Cleaning and Repairing, then Normals > "
    "Re-Orient all faces coherently)";

std::string edge_name(int a, int b) {
  return "edge (" + std::to_string(a) + ", " + std::to_string(b) + ")";
}

// One triangle side, stored under its undirected key (lo, hi).
struct HalfEdge {
  int lo, hi;
  int triangle;
  int opposite;  // third vertex of the triangle
  bool forward;  // traversed lo -> hi
};

void check_triangles(const Mesh& mesh) {
  const int n = mesh.vertex_count();
  for (int t = 0; t < mesh.triangle_count(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int v : tri) {
      if (v < 0 || v >= n) {
        throw Error("triangle " + std::to_string(t) + " refers to vertex " + std::to_string(v) +
                        ", but the mesh has " + std::to_string(n) + " vertices",
                    "use vertex indices 0 .. " + std::to_string(n - 1));
      }
    }
    const std::string corners =
        std::to_string(tri[0]) + ", " + std::to_string(tri[1]) + ", " + std::to_string(tri[2]);
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) {
      throw Error("degenerate triangle " + std::to_string(t) + ": vertex repeated (" + corners + ")",
                  "remove the triangle and merge its vertices");
    }
    const Vec3 e1 = mesh.vertices.col(tri[1]) - mesh.vertices.col(tri[0]);
    const Vec3 e2 = mesh.vertices.col(tri[2]) - mesh.vertices.col(tri[0]);
    const Vec3 e3 = mesh.vertices.col(tri[2]) - mesh.vertices.col(tri[1]);
    const double longest2 = std::max({e1.squaredNorm(), e2.squaredNorm(), e3.squaredNorm()});
    if (!(e1.cross(e2).norm() > 1e-12 * longest2)) {
      throw Error("degenerate triangle " + std::to_string(t) + ": vertices " + corners +
                      " are collinear or coincident (zero area)",
                  "remesh the surface so that every triangle has a non-zero area");
    }
  }
}

// Groups the three sides of every triangle by undirected edge; each edge must have exactly two
// triangles, traversing it in opposite directions.
std::vector<Edge> build_edges(const Mesh& mesh) {
  std::vector<HalfEdge> half;
  half.reserve(3 * mesh.triangles.size());
  for (int t = 0; t < mesh.triangle_count(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = tri[k], b = tri[(k + 1) % 3], c = tri[(k + 2) % 3];
      half.push_back({std::min(a, b), std::max(a, b), t, c, a < b});
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.triangle < y.triangle;
  });

  std::vector<Edge> edges;
  edges.reserve(half.size() / 2);
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
    const HalfEdge& h = half[i];
    const std::string name = edge_name(h.lo, h.hi);
    if (j - i == 1) {
      throw Error("mesh not closed: " + name + " belongs only to triangle " +
                      std::to_string(h.triangle) + " (a hole)",
                  kFixMesh);
    }
    if (j - i > 2) {
      std::string list;
      for (std::size_t k = i; k < j; ++k) {
        list += (k > i ? ", " : "") + std::to_string(half[k].triangle);
      }
      throw Error("mesh not manifold: " + name + " is shared by " + std::to_string(j - i) +
                      " triangles (" + list + ")",
                  kFixMesh);
    }
    const HalfEdge& g = half[i + 1];
    if (h.forward == g.forward) {
      throw Error("mesh not consistently oriented: triangles " + std::to_string(h.triangle) +
                      " and " + std::to_string(g.triangle) + " both traverse " + name +
                      " in the same direction (one of them is flipped)",
                  kFixMesh);
    }
    const HalfEdge& f = h.forward ? h : g;  // traverses lo -> hi
    const HalfEdge& r = h.forward ? g : h;
    edges.push_back({h.lo, h.hi, f.triangle, r.triangle, f.opposite, r.opposite});
    i = j;
  }
  return edges;
}

// One-ring of every vertex, counter-clockwise seen from outside: triangle (v, a, b) is followed
// around v by triangle (v, b, c). All triangles at v must form one closed fan.
void build_neighbours(const Mesh& mesh, Topology& topology) {
  const int n = mesh.vertex_count();
  std::vector<int> offsets(n + 1, 0);
  for (const auto& tri : mesh.triangles) {
    for (int v : tri) ++offsets[v + 1];
  }
  for (int v = 0; v < n; ++v) {
    if (offsets[v + 1] == 0) {
      throw Error("vertex " + std::to_string(v) + " belongs to no triangle",
                  "remove unreferenced vertices from the mesh");
    }
    offsets[v + 1] += offsets[v];
  }
  // fan[offsets[v] + k] = (a, b): the other two vertices, in order, of the k-th triangle at v.
  std::vector<std::array<int, 2>> fan(offsets[n]);
  std::vector<int> fill(offsets.begin(), offsets.end() - 1);
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) fan[fill[tri[k]]++] = {tri[(k + 1) % 3], tri[(k + 2) % 3]};
  }

  topology.neighbour_offsets = offsets;
  topology.neighbours.resize(offsets[n]);
  for (int v = 0; v < n; ++v) {
    const auto first = fan.begin() + offsets[v], last = fan.begin() + offsets[v + 1];
    const int start = (*first)[0];
    int current = start;
    for (auto slot = topology.neighbours.begin() + offsets[v];
         slot != topology.neighbours.begin() + offsets[v + 1]; ++slot) {
      if (slot != topology.neighbours.begin() + offsets[v] && current == start) {
        throw Error("mesh not manifold at vertex " + std::to_string(v) + ": its " +
                        std::to_string(last - first) +
                        " triangles form more than one fan (surfaces touching at a point)",
                    kFixMesh);
      }
      *slot = current;
      // Found: after build_edges, edge (v, current) has a triangle traversing v -> current.
      current = (*std::find_if(first, last, [current](const auto& ab) { return ab[0] == current; }))[1];
    }
  }
}

}  // namespace

Topology build_topology(const Mesh& mesh) {
  if (mesh.triangle_count() == 0) {
    throw Error("mesh has no triangles", "give a closed triangle mesh");
  }
  check_triangles(mesh);
  Topology topology;
  topology.edges = build_edges(mesh);
  build_neighbours(mesh, topology);

  // Closed and consistent, so the signed enclosed volume says whether the triangles face out.
  const Vec3 origin = mesh.vertices.col(0);
  double six_volume = 0.0;
  for (const auto& tri : mesh.triangles) {
    six_volume += (mesh.vertices.col(tri[0]) - origin)
                      .dot((mesh.vertices.col(tri[1]) - origin).cross(mesh.vertices.col(tri[2]) - origin));
  }
  if (!(six_volume > 0.0)) {
    throw Error("mesh oriented inward: its triangles are clockwise seen from outside (the "
                "enclosed volume comes out negative)",
                "reverse the vertex order of every triangle");
  }
  return topology;
}

}  // namespace plexus::membrane

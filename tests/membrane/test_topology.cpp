// Connectivity of closed meshes, and the refusal of meshes that are not closed, manifold and
// consistently outward oriented.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "plexus/common/error.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/topology.hpp"

namespace plexus::membrane {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// True if triangle t visits a then b in its counter-clockwise order.
bool traverses(const Mesh& mesh, int t, int a, int b) {
  const auto& tri = mesh.triangles[t];
  for (int k = 0; k < 3; ++k) {
    if (tri[k] == a && tri[(k + 1) % 3] == b) return true;
  }
  return false;
}

bool has_corner(const Mesh& mesh, int t, int v) {
  const auto& tri = mesh.triangles[t];
  return std::find(tri.begin(), tri.end(), v) != tri.end();
}

std::string refusal(const Mesh& mesh) {
  try {
    build_topology(mesh);
  } catch (const Error& e) {
    EXPECT_FALSE(e.fix().empty());
    return e.what();
  }
  return "accepted";
}

// The four faces, counter-clockwise seen from outside, of the tetrahedron with corners o, o + X,
// o + Y, o + Z for a right-handed frame X, Y, Z (indices of those corners).
void add_tetrahedron(Mesh& mesh, std::array<int, 4> corner) {
  for (const auto& [a, b, c] : {std::array{0, 2, 1}, std::array{0, 1, 3}, std::array{0, 3, 2}, std::array{1, 2, 3}}) {
    mesh.triangles.push_back({corner[a], corner[b], corner[c]});
  }
}

Positions columns(std::initializer_list<Vec3> points) {
  Positions x(3, static_cast<Eigen::Index>(points.size()));
  Eigen::Index i = 0;
  for (const Vec3& p : points) x.col(i++) = p;
  return x;
}

TEST(Topology, IcosphereIsAClosedGenusZeroSurface) {
  for (int n = 0; n <= 4; ++n) {
    const Mesh mesh = icosphere(n, 1.0);
    const Topology topology = build_topology(mesh);
    const int V = mesh.vertex_count(), E = static_cast<int>(topology.edges.size()), F = mesh.triangle_count();
    EXPECT_EQ(V - E + F, 2) << "Euler characteristic, subdivisions " << n;
    EXPECT_EQ(2 * E, 3 * F);
    for (const Edge& e : topology.edges) {
      ASSERT_LT(e.v0, e.v1);
      ASSERT_NE(e.t0, e.t1);
      ASSERT_TRUE(traverses(mesh, e.t0, e.v0, e.v1));
      ASSERT_TRUE(traverses(mesh, e.t1, e.v1, e.v0));
      ASSERT_TRUE(has_corner(mesh, e.t0, e.opposite0) && e.opposite0 != e.v0 && e.opposite0 != e.v1);
      ASSERT_TRUE(has_corner(mesh, e.t1, e.opposite1) && e.opposite1 != e.v0 && e.opposite1 != e.v1);
    }
  }
}

TEST(Topology, IcosphereValencesAreFiveAtTheTwelveCornersAndSixElsewhere) {
  const Mesh mesh = icosphere(3, 1.0);
  const Topology topology = build_topology(mesh);
  ASSERT_EQ(static_cast<int>(topology.neighbour_offsets.size()), mesh.vertex_count() + 1);
  int fives = 0;
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const int k = valence(topology, v);
    ASSERT_TRUE(k == 5 || k == 6) << "vertex " << v << " has " << k << " neighbours";
    fives += k == 5;
  }
  EXPECT_EQ(fives, 12);
}

TEST(Topology, OneRingIsCounterClockwiseSeenFromOutside) {
  const Mesh mesh = icosphere(2, 1.0);
  const Topology topology = build_topology(mesh);
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const int begin = topology.neighbour_offsets[v], count = valence(topology, v);
    for (int k = 0; k < count; ++k) {
      const int a = topology.neighbours[begin + k], b = topology.neighbours[begin + (k + 1) % count];
      const bool found = std::any_of(mesh.triangles.begin(), mesh.triangles.end(), [&](const auto& tri) {
        return (tri[0] == v && tri[1] == a && tri[2] == b) || (tri[1] == v && tri[2] == a && tri[0] == b) ||
               (tri[2] == v && tri[0] == a && tri[1] == b);
      });
      ASSERT_TRUE(found) << "no triangle (" << v << ", " << a << ", " << b << ")";
    }
  }
}

TEST(Topology, IcosphereTrianglesFaceOutward) {
  const Mesh mesh = icosphere(2, 1.0);
  for (const auto& [a, b, c] : mesh.triangles) {
    const Vec3 x0 = mesh.vertices.col(a), x1 = mesh.vertices.col(b), x2 = mesh.vertices.col(c);
    ASSERT_GT((x1 - x0).cross(x2 - x0).dot(x0 + x1 + x2), 0.0);
  }
}

TEST(Topology, RefusesAFlippedTriangle) {
  Mesh mesh = icosphere(1, 1.0);
  std::swap(mesh.triangles[7][1], mesh.triangles[7][2]);
  EXPECT_THAT(refusal(mesh), AllOf(HasSubstr("not consistently oriented"), HasSubstr("7"),
                                   HasSubstr("same direction")));
}

TEST(Topology, RefusesAHole) {
  Mesh mesh = icosphere(1, 1.0);
  const auto removed = mesh.triangles[5];
  mesh.triangles.erase(mesh.triangles.begin() + 5);
  const std::string message = refusal(mesh);
  EXPECT_THAT(message, AllOf(HasSubstr("not closed"), HasSubstr("a hole")));
  // The edge named is a side of the removed triangle.
  const bool names_a_side = message.find("edge (" + std::to_string(std::min(removed[0], removed[1]))) != std::string::npos ||
                            message.find("edge (" + std::to_string(std::min(removed[1], removed[2]))) != std::string::npos ||
                            message.find("edge (" + std::to_string(std::min(removed[2], removed[0]))) != std::string::npos;
  EXPECT_TRUE(names_a_side) << message;
}

TEST(Topology, RefusesAnEdgeSharedByFourTriangles) {
  // Two tetrahedra glued along the edge (0, 1) only; the second is the first turned by pi about x.
  Mesh mesh;
  mesh.vertices = columns({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, -1, 0}, {0, 0, -1}});
  add_tetrahedron(mesh, {0, 1, 2, 3});
  add_tetrahedron(mesh, {0, 1, 4, 5});
  EXPECT_THAT(refusal(mesh), AllOf(HasSubstr("not manifold"), HasSubstr("edge (0, 1)"), HasSubstr("4 triangles")));
}

TEST(Topology, RefusesTwoSurfacesTouchingAtAVertex) {
  // Two tetrahedra sharing only vertex 0; the second has the right-handed frame -y, -x, -z.
  Mesh mesh;
  mesh.vertices = columns({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, -1, 0}, {-1, 0, 0}, {0, 0, -1}});
  add_tetrahedron(mesh, {0, 1, 2, 3});
  add_tetrahedron(mesh, {0, 4, 5, 6});
  EXPECT_THAT(refusal(mesh), AllOf(HasSubstr("not manifold at vertex 0"), HasSubstr("more than one fan")));
}

TEST(Topology, AcceptsATetrahedron) {
  Mesh mesh;
  mesh.vertices = columns({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}});
  add_tetrahedron(mesh, {0, 1, 2, 3});
  const Topology topology = build_topology(mesh);
  EXPECT_EQ(topology.edges.size(), 6u);
  EXPECT_EQ(topology.neighbours.size(), 12u);
}

TEST(Topology, RefusesADegenerateTriangle) {
  Mesh mesh = icosphere(1, 1.0);
  const auto& tri = mesh.triangles[3];
  mesh.vertices.col(tri[2]) = 0.5 * (mesh.vertices.col(tri[0]) + mesh.vertices.col(tri[1]));
  EXPECT_THAT(refusal(mesh), AllOf(HasSubstr("degenerate triangle"), HasSubstr("zero area")));

  Mesh repeated = icosphere(0, 1.0);
  repeated.triangles[2][1] = repeated.triangles[2][0];
  EXPECT_THAT(refusal(repeated), AllOf(HasSubstr("degenerate triangle 2"), HasSubstr("vertex repeated")));
}

TEST(Topology, RefusesAnInsideOutMesh) {
  Mesh mesh = icosphere(1, 1.0);
  for (auto& tri : mesh.triangles) std::swap(tri[1], tri[2]);
  EXPECT_THAT(refusal(mesh), HasSubstr("oriented inward"));
}

TEST(Topology, RefusesBadIndicesAndUnusedVertices) {
  Mesh mesh = icosphere(0, 1.0);
  mesh.triangles[4][0] = 12;
  EXPECT_THAT(refusal(mesh), AllOf(HasSubstr("triangle 4 refers to vertex 12"), HasSubstr("12 vertices")));

  Mesh extra = icosphere(0, 1.0);
  extra.vertices.conservativeResize(3, 13);
  extra.vertices.col(12) = Vec3(2, 0, 0);
  EXPECT_THAT(refusal(extra), HasSubstr("vertex 12 belongs to no triangle"));
}

}  // namespace
}  // namespace plexus::membrane

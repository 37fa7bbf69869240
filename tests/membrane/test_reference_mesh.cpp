// The reference-mesh attachment (docs/protocol.md 4.1.2, membrane/reference_mesh.hpp): the text
// round trip is exact, a malformed or inward file is refused naming the attachment, and a mesh that
// is not the config's cell is told apart from it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "plexus/common/error.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/reference_mesh.hpp"

using namespace plexus;
using namespace plexus::membrane;

namespace {

Mesh placed_cell() {
  Mesh m = icosphere(2, 3e-6);
  transform(m, Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix(), Vec3(2e-5, 1.3e-5, 7.1e-6));
  return m;
}

std::span<const std::byte> bytes(const std::string& s) { return std::as_bytes(std::span<const char>(s.data(), s.size())); }

std::string refusal(const std::string& text) {
  try {
    parse_reference_mesh(bytes(text), reference_mesh_name(3));
  } catch (const Error& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

// Fails if the text lost digits (e.g. write_ply printing with the default 6 significant digits).
TEST(ReferenceMesh, RoundTripIsBitExact) {
  const Mesh m = placed_cell();
  const Mesh back = parse_reference_mesh(bytes(reference_mesh_text(m)), reference_mesh_name(0));
  ASSERT_EQ(back.vertex_count(), m.vertex_count());
  ASSERT_EQ(back.triangles, m.triangles);
  for (int v = 0; v < m.vertex_count(); ++v)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(back.vertices(k, v), m.vertices(k, v)) << "node " << v;
  EXPECT_EQ(reference_mesh_mismatch(back, m, 0.0), "");
  EXPECT_EQ(reference_mesh_name(12), "reference_meshes/cell_12.ply");
}

// Each malformed file is refused naming the attachment; fails if read_ply's checks (read_ply ->
// checked(): topology, orientation, finite nodes) were bypassed.
TEST(ReferenceMesh, MalformedIsRefusedNamingTheAttachment) {
  const std::string good = reference_mesh_text(placed_cell());
  const std::string truncated = good.substr(0, good.size() / 2);
  std::string out_of_range = good;
  out_of_range.replace(out_of_range.rfind("\n3 "), std::string::npos, "\n3 0 1 9999\n");
  Mesh inward = placed_cell();
  for (auto& t : inward.triangles) std::swap(t[1], t[2]);
  std::string nan_node = good;
  const auto first_node = nan_node.find("end_header\n") + 11;
  nan_node.replace(first_node, nan_node.find(' ', first_node) - first_node, "nan");
  for (const auto& [what, text] : std::vector<std::pair<std::string, std::string>>{
           {"not PLY", "hello\n"},
           {"truncated", truncated},
           {"index out of range", out_of_range},
           {"inward", reference_mesh_text(inward)},
           {"NaN node", nan_node},
           {"empty", ""}}) {
    const std::string r = refusal(text);
    EXPECT_NE(r, "accepted") << what;
    EXPECT_NE(r.find("reference_meshes/cell_3.ply"), std::string::npos) << what << ": " << r;
  }
}

// Fails if reference_mesh_mismatch compared only the node count.
TEST(ReferenceMesh, AnotherCellIsToldApart) {
  const Mesh m = placed_cell();
  Mesh moved = m;
  moved.vertices(1, 12) += 1e-7;
  EXPECT_NE(reference_mesh_mismatch(moved, m, 1e-9).find("node 12"), std::string::npos);
  EXPECT_EQ(reference_mesh_mismatch(moved, m, 1e-6), "");
  Mesh reordered = m;
  std::swap(reordered.triangles[0], reordered.triangles[1]);
  EXPECT_NE(reference_mesh_mismatch(reordered, m, 1e-9).find("triangle 0"), std::string::npos);
  EXPECT_NE(reference_mesh_mismatch(icosphere(3, 3e-6), m, 1e-9).find("nodes"), std::string::npos);
}

// The tetrahedron of the golden WELCOME (coupler/protocol/tools/golden_examples.hpp, shown in
// docs/protocol.md 4.1.2) is exactly what the writer gives; fails if either changes alone.
TEST(ReferenceMesh, TheDocumentedExampleIsWhatTheWriterWrites) {
  Mesh tetra;
  tetra.vertices.resize(3, 4);
  tetra.vertices << 0, 1e-6, 0, 0,  //
      0, 0, 1e-6, 0,                //
      0, 0, 0, 1e-6;
  tetra.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const std::string documented =
      "ply\nformat ascii 1.0\n"
      "comment plexus membrane mesh: lengths in metres, triangles counter-clockwise seen from outside\n"
      "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
      "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1e-06 0 0\n0 1e-06 0\n0 0 1e-06\n"
      "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  EXPECT_EQ(reference_mesh_text(tetra), documented);
  EXPECT_EQ(reference_mesh_mismatch(parse_reference_mesh(bytes(documented), reference_mesh_name(0)), tetra, 0.0), "");
}

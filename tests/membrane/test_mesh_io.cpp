// PLY and OFF files: exact round trips, files written by other tools, and refusals that name the
// file and the fault.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <Eigen/Geometry>

#include "plexus/common/error.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/mesh_io.hpp"

namespace plexus::membrane {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// Tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1), faces counter-clockwise seen from outside.
const char* const kTetrahedronOff =
    "OFF\n"
    "# a comment\n"
    "4 4 6\n"
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
    "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3 255 0 0\n";  // a face colour, allowed by OFF

const char* const kTetrahedronPlyHeader =
    "ply\nformat ascii 1.0\ncomment from another tool\n"
    "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\n"
    "element face 4\nproperty list uchar int vertex_indices\n"
    "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
    "end_header\n";
const char* const kTetrahedronPlyBody =
    "0 0 0 9\n1 0 0 9\n0 1 0 9\n0 0 1 9\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n0 1\n";

Mesh placed_cell() {
  Mesh mesh = evans_fung_rbc(3);
  transform(mesh, Eigen::AngleAxisd(0.9, Vec3(1, 2, 3).normalized()).toRotationMatrix(), Vec3(1.3e-5, -2.2e-5, 7e-6));
  return mesh;
}

void expect_identical(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.vertex_count(), b.vertex_count());
  EXPECT_TRUE((a.vertices.array() == b.vertices.array()).all()) << "coordinates differ in some bit";
  EXPECT_EQ(a.triangles, b.triangles);
}

std::string refusal(const std::string& text, bool ply) {
  std::istringstream in(text);
  try {
    ply ? read_ply(in, "cell.ply") : read_off(in, "cell.off");
  } catch (const Error& e) {
    EXPECT_FALSE(e.fix().empty());
    return e.what();
  }
  return "accepted";
}

TEST(MeshIo, PlyAndOffRoundTripsAreExact) {
  const Mesh mesh = placed_cell();
  const auto directory = std::filesystem::path(PLEXUS_BINARY_DIR) / "test_membrane_mesh_io";
  std::filesystem::create_directories(directory);
  for (const char* name : {"cell.ply", "cell.off", "cell.PLY"}) {
    write_mesh(mesh, directory / name);
    expect_identical(read_mesh(directory / name), mesh);
  }
}

TEST(MeshIo, ReadsFilesFromOtherTools) {
  std::istringstream off(kTetrahedronOff);
  const Mesh a = read_off(off, "tetrahedron.off");
  EXPECT_EQ(a.vertex_count(), 4);
  EXPECT_EQ(a.triangles.back(), (std::array<int, 3>{1, 2, 3}));

  std::istringstream ply(std::string(kTetrahedronPlyHeader) + kTetrahedronPlyBody);
  const Mesh b = read_ply(ply, "tetrahedron.ply");
  expect_identical(a, b);
}

TEST(MeshIo, ReadsBinaryLittleEndianPly) {
  std::string file =
      "ply\r\nformat binary_little_endian 1.0\r\nelement vertex 4\r\nproperty double x\r\n"
      "property double y\r\nproperty double z\r\nproperty uchar red\r\n"
      "element face 4\r\nproperty list uint8 uint32 vertex_index\r\nend_header\r\n";
  const double corners[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& x : corners) {
    for (double c : x) file.append(reinterpret_cast<const char*>(&c), sizeof c);  // little-endian host
    file.push_back('\x7f');
  }
  for (const auto& face : {std::array<std::uint32_t, 3>{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}) {
    file.push_back('\x03');
    file.append(reinterpret_cast<const char*>(face.data()), 3 * sizeof(std::uint32_t));
  }
  std::istringstream in(file);
  const Mesh mesh = read_ply(in, "binary.ply");
  std::istringstream off(kTetrahedronOff);
  expect_identical(mesh, read_off(off, "tetrahedron.off"));

  std::istringstream truncated(file.substr(0, file.size() - 5));
  EXPECT_THAT([&] { read_ply(truncated, "binary.ply"); },
              ::testing::ThrowsMessage<Error>(AllOf(HasSubstr("binary.ply"), HasSubstr("truncated"), HasSubstr("face 3"))));
}

TEST(MeshIo, RefusesTruncatedFiles) {
  const std::string body = kTetrahedronPlyBody;
  EXPECT_THAT(refusal(kTetrahedronPlyHeader + body.substr(0, body.find("3 1 2 3")), true),
              AllOf(HasSubstr("cell.ply"), HasSubstr("truncated"), HasSubstr("face 3")));
  EXPECT_THAT(refusal("ply\nformat ascii 1.0\nelement vertex 4\n", true), HasSubstr("no 'end_header'"));
  const std::string off = kTetrahedronOff;
  EXPECT_THAT(refusal(off.substr(0, off.find("3 1 2 3")), false),
              AllOf(HasSubstr("cell.off"), HasSubstr("truncated"), HasSubstr("4 faces")));
}

TEST(MeshIo, RefusesNonTriangularFaces) {
  const char* const square_pyramid_off =
      "OFF\n5 5 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n"
      "4 0 3 2 1\n3 0 1 4\n3 1 2 4\n3 2 3 4\n3 3 0 4\n";
  EXPECT_THAT(refusal(square_pyramid_off, false), AllOf(HasSubstr("face 0 has 4 corners"), HasSubstr("only triangle")));
  const std::string body = kTetrahedronPlyBody;
  std::string quad = body;
  quad.replace(quad.find("3 0 1 3"), 7, "4 0 1 3 2");
  EXPECT_THAT(refusal(kTetrahedronPlyHeader + quad, true), HasSubstr("face 1 has 4 corners"));
}

TEST(MeshIo, RefusesMeshesThatAreNotClosedManifoldOriented) {
  std::string flipped = kTetrahedronOff;
  flipped.replace(flipped.find("3 0 1 3"), 7, "3 0 3 1");
  EXPECT_THAT(refusal(flipped, false), AllOf(HasSubstr("cell.off"), HasSubstr("not consistently oriented")));

  std::string hole = kTetrahedronOff;
  hole.replace(hole.find("4 4 6"), 5, "4 3 6");
  hole.erase(hole.find("3 1 2 3"));
  EXPECT_THAT(refusal(hole, false), AllOf(HasSubstr("cell.off"), HasSubstr("not closed")));

  std::string body = kTetrahedronPlyBody;
  body.replace(body.find("3 0 2 1"), 7, "3 0 2 7");
  EXPECT_THAT(refusal(kTetrahedronPlyHeader + body, true), HasSubstr("face 0 refers to vertex 7"));
}

TEST(MeshIo, RefusesMalformedFiles) {
  const std::string header = kTetrahedronPlyHeader, body = kTetrahedronPlyBody;
  EXPECT_THAT(refusal("plx\n", true), HasSubstr("not a PLY file"));
  std::string big_endian = header;
  big_endian.replace(big_endian.find("ascii"), 5, "binary_big_endian");
  EXPECT_THAT(refusal(big_endian + body, true), HasSubstr("only ascii and binary_little_endian"));
  std::string no_faces = header;
  no_faces.replace(no_faces.find("element face"), 12, "element side");
  EXPECT_THAT(refusal(no_faces + body, true), HasSubstr("no 'face' element"));
  std::string bad_number = body;
  bad_number.replace(0, 1, "zero");
  EXPECT_THAT(refusal(header + bad_number, true), AllOf(HasSubstr("malformed"), HasSubstr("vertex 0")));
  EXPECT_THAT(refusal(header + body + "1 2\n", true), HasSubstr("after the last element"));
  EXPECT_THAT(refusal(std::string(kTetrahedronOff) + "3 0 1 2\n", false), HasSubstr("after the last face"));
  EXPECT_THAT(refusal("COFF\n4 4 6\n", false), HasSubstr("not an OFF file"));
  std::string nan = kTetrahedronOff;
  nan.replace(nan.find("1 0 0"), 5, "1 nan 0");
  EXPECT_THAT(refusal(nan, false), HasSubstr("non-finite"));

  EXPECT_THAT([] { read_mesh("cell.stl"); }, ::testing::ThrowsMessage<Error>(HasSubstr("unknown mesh format '.stl'")));
  EXPECT_THAT([] { read_mesh("/nonexistent/cell.ply"); }, ::testing::ThrowsMessage<Error>(HasSubstr("cannot open")));
}

}  // namespace
}  // namespace plexus::membrane

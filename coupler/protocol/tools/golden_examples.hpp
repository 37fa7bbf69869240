// The example message of each type written to tests/protocol/golden by plexus-golden and
// shown in docs/protocol.md §8. Values are chosen to exercise every encoding rule: a
// non-zero session, sequence and step, negative and tiny floats, a u8 attachment.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"

namespace plexus::protocol::golden {

inline constexpr std::uint64_t session = 0x0123456789abcdefULL;

// Two membrane nodes: X [m], F [N], u [m/s].
inline constexpr std::array<double, 6> positions = {1.0e-6, 2.0e-6, 3.0e-6, 4.0e-6, 5.0e-6, 6.0e-6};
inline constexpr std::array<double, 6> forces = {1.0e-12, -2.0e-12, 0.5e-12, 0.0, 0.0, -1.0e-12};
inline constexpr std::array<double, 6> velocities = {1.0e-4, 0.0, -2.5e-5, 3.0e-4, 1.0e-5, 0.0};
inline constexpr std::array<std::byte, 4> geometry = {std::byte{0x00}, std::byte{0x01}, std::byte{0xff},
                                                      std::byte{0x7f}};

// A reference mesh attachment (docs/protocol.md 4.1.2): a tetrahedron, as write_ply writes it
// (tests/membrane/test_reference_mesh.cpp checks that it does).
inline constexpr std::string_view reference_mesh =
    "ply\nformat ascii 1.0\n"
    "comment plexus membrane mesh: lengths in metres, triangles counter-clockwise seen from outside\n"
    "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
    "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1e-06 0 0\n0 1e-06 0\n0 0 1e-06\n"
    "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

struct Example {
  std::string file;  // golden/<file>.bin
  Message message;
};

inline Message stamped(Message m, std::uint64_t s, std::uint64_t sequence) {
  m.header.session = s;
  m.header.sequence = sequence;
  return m;
}

inline std::vector<Example> examples() {
  std::vector<Example> e;
  e.push_back({"hello", stamped(make_hello({"membrane/0", "plexus 0.1.0", {"checkpoint", "output", std::string(streamed_steps)}}), 0, 0)});
  e.push_back({"welcome", stamped(make_welcome({session, "[cells]\ncount = 1\n", "SI", true},
                                               {Field::borrow_bytes("geometry", geometry),
                                                Field::borrow_bytes("reference_meshes/cell_0.ply",
                                                                    std::as_bytes(std::span<const char>(
                                                                        reference_mesh.data(), reference_mesh.size())))}),
                                  session, 0)});
  e.push_back({"config", stamped(make_config({642, 1.0e-7, "642 nodes, Skalak"}), session, 1)});
  e.push_back({"step", stamped(make_step(12, 1.2e-6, 1.0e-7), session, 3)});
  e.push_back({"positions_forces",
               stamped(forward_node_data(make_positions_forces(12, 1.2e-6, 1.0e-7, positions, forces), "membrane/0", true),
                       session, 4)});
  e.push_back({"velocities", stamped(make_velocities(12, 1.2e-6, 1.0e-7, velocities, "membrane/0"), session, 5)});
  e.push_back({"step_done", stamped(make_step_done(13, 1.3e-6), session, 6)});
  e.push_back({"checkpoint",
               stamped(make_checkpoint(100, 1.0e-5, "/runs/channel/checkpoints/step_0000000100"), session, 7)});
  e.push_back({"checkpoint_done", stamped(make_checkpoint_done(100, {"membrane_0.h5"}), session, 8)});
  e.push_back({"output", stamped(make_output(100, 1.0e-5, "/runs/channel"), session, 9)});
  e.push_back({"output_done",
               stamped(make_output_done(100, {"/runs/channel/cell_0.csv", "/runs/channel/cells_00000100.h5"}), session, 10)});
  e.push_back({"error", stamped(make_error(DecodeError(DecodeFault::major_mismatch, "HELLO", "protocol 1.x",
                                                       "protocol 2.0"),
                                           "coupler", "membrane/0"),
                                session, 1)});
  e.push_back({"abort", stamped(make_abort({"membrane/0", "membrane solver diverged at step 12"}), session, 11)});
  e.push_back({"bye", stamped(make_bye("end time reached"), session, 12)});
  return e;
}

// Golden file container: for each frame, its length (u32, little-endian) then its bytes.
inline std::vector<std::byte> container(const Frames& frames) {
  std::vector<std::byte> out;
  for (std::size_t i = 0; i < frames.count(); ++i) {
    const auto f = frames.frame(i);
    const auto n = static_cast<std::uint32_t>(f.size());
    for (int b = 0; b < 4; ++b) out.push_back(std::byte(static_cast<std::uint8_t>(n >> (8 * b))));
    out.insert(out.end(), f.begin(), f.end());
  }
  return out;
}

}  // namespace plexus::protocol::golden

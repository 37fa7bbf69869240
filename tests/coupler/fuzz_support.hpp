// What the fuzz tests (test_fuzz.cpp) and the other-uid test (test_other_uid.cpp) share: raw
// ZeroMQ frames in and out, strangers that inject fuzzed messages into a coupler's endpoint, the
// small coupled scene they run, and the comparison of two runs' results bit for bit.
#pragma once
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "fuzz_messages.hpp"
#include "plexus/protocol/messages.hpp"

namespace plexus::fuzz {

// Sends frames (after a routing id frame when `to` is given) without blocking; false if ZeroMQ
// would have blocked.
bool send_frames(zmq::socket_t& socket, const Frames& frames, const std::string* to = nullptr);

struct Got {
  std::string from;                          // the routing id on a ROUTER, else ""
  std::optional<protocol::Message> message;  // decoded (no session or sequence check)
  std::string refusal;                       // why it did not decode
};
std::optional<Got> receive(zmq::socket_t& socket, bool router, std::chrono::milliseconds timeout);

// The session a coupler's log names ("listening on ... (session N)"), once it is there.
std::optional<std::uint64_t> session_in_log(const std::filesystem::path& log);
// Waits until `log` holds `text` (true) or `timeout` passes (false).
bool wait_for_text(const std::filesystem::path& log, const std::string& text, std::chrono::milliseconds timeout);

// What a batch of strangers did.
struct Injected {
  std::size_t cases = 0;      // fuzzed messages sent
  std::size_t strangers = 0;  // connections they came over
  std::size_t floods = 0;     // HELLO floods (30 connections each)
  std::size_t cuts = 0;       // messages cut by a disconnect mid-transfer
  std::size_t raw = 0;        // raw socket connections with bytes that are no ZMTP
  std::map<std::string, std::size_t> by_family;
  std::string summary() const;
};

// Strangers (docs/protocol.md 4.1.1) against the coupler at `endpoint`: `cases` fuzzed messages
// made from the golden examples, half of them with the run's `session` (as read from a log),
// over connections of random routing ids (1 to 8 messages each, then a disconnect), and every 40
// cases a HELLO flood, a message cut by a disconnect mid-transfer, or raw bytes on a plain socket
// (`raw_address`: the ipc socket's path, or "127.0.0.1:PORT"). Never sends a HELLO as `fluid`
// from routing id `fluid` (a stranger may take a role before its participant: docs/protocol.md
// 4.1.1, last paragraph). Stops early when `stop()` says so.
Injected inject_strangers(const std::string& endpoint, const std::string& raw_address, std::uint64_t session,
                          Generator& gen, std::size_t cases, const std::function<bool()>& stop = {});

// True when a new stranger's foreign bytes are answered with ERROR within `timeout`: the coupler
// at `endpoint` still reads its socket. ERRORs to strangers are rate-limited (10 a second over
// all of them, docs/protocol.md 4.1.1), so it asks anew, from another routing id, every 0.4 s,
// and takes a late answer to any of its questions.
bool answers_a_stranger(const std::string& endpoint, std::chrono::milliseconds timeout);

// A copy of tests/coupler/scenes/conform_membrane.toml (12 um box, a 42-node Skalak sphere) in a
// shear flow (walls at z moving at 20 mm/s) run for `steps` steps with output every `output_every` (cells, fluid velocity), checkpoints every
// `checkpoint_every`, and this [coupling] endpoint if not empty.
std::filesystem::path small_coupled_scene(const std::filesystem::path& dir, int steps, int output_every,
                                          int checkpoint_every, const std::string& endpoint = "");

// The results of two runs compared: every CSV, XDMF and text file byte for byte, every HDF5
// dataset and attribute bit for bit, the same files in both; logs, summary.txt (wall times), the scene copy and
// the socket left out; the checkpoint manifests without the SHA-256 of HDF5 files (which hold
// creation times) and, when `same_scene` is false, of the scene. Returns the differences, empty when identical; `compared` counts the files.
std::vector<std::string> compare_runs(const std::filesystem::path& a, const std::filesystem::path& b, bool same_scene,
                                      std::size_t* compared = nullptr);

// A coupler's log as a stranger may have touched it: a control character other than a newline, a
// line that is not one of the coupler's (a quoted text with a newline in it), or a "run aborted"
// line in a run that passed. Empty when clean.
std::string log_faults(const std::filesystem::path& log);

}  // namespace plexus::fuzz

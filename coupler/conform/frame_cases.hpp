// What the two sides of plexus-conform play alike (docs/conformance.md): headers of another
// protocol version, malformed frames that must be answered with ERROR naming a fault, and the
// loss of the played peer.
#pragma once
#include <signal.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "cases.hpp"
#include "wire.hpp"

namespace plexus::conform {

// A header of protocol 2.0, and one of protocol 1.9 (docs/protocol.md §6).
inline void as_protocol_2_0(RawFrames& f) {
  put_u16(f, major_at, 2);
  put_u16(f, minor_at, 0);
}
inline void as_protocol_1_9(RawFrames& f) { put_u16(f, minor_at, 9); }
inline void as_protocol_1_1(RawFrames& f) { put_u16(f, minor_at, 1); }

// A malformed frame: how a well-formed message is mangled, and the fault its ERROR must name.
struct Malformed {
  std::string fault;
  std::function<void(RawFrames&)> mangle;
};

// The cases both sides list alike, in this order: the malformed frames, each made a case by
// `refused` (`session` and `sequence` are values the receiver does not expect there), then the
// played peer killed and frozen, made a case by `peer_lost` of the signal.
inline std::vector<NamedCase> failure_cases(const std::function<Case(const Malformed&)>& refused,
                                            const std::function<Case(int sig)>& peer_lost, std::uint64_t session,
                                            std::uint64_t sequence) {
  return {
      {"wrong-session", refused({"wrong_session", [session](RawFrames& f) { put_u64(f, session_at, session); }})},
      {"unknown-type", refused({"unknown_type", [](RawFrames& f) { put_u16(f, type_at, 99); }})},
      {"truncated-frame", refused({"truncated", [](RawFrames& f) { f[0].resize(40); }})},
      {"oversized-frame", refused({"oversized", [](RawFrames& f) { f[0].resize(64); }})},
      {"out-of-order-sequence", refused({"out_of_order", [sequence](RawFrames& f) { put_u64(f, sequence_at, sequence); }})},
      {"peer-killed", peer_lost(SIGKILL)},
      {"peer-frozen", peer_lost(SIGSTOP)},
  };
}

// Appends `more` to `cases`.
inline void append(std::vector<NamedCase>& cases, std::vector<NamedCase> more) {
  cases.insert(cases.end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
}

// Sends `m` mangled as `frame` says; the peer must answer ERROR naming its fault within 10 s.
inline void send_malformed(RawPeer& peer, const protocol::Message& m, const Malformed& frame) {
  using namespace std::chrono_literals;
  peer.send(m, frame.mangle);
  expect_error_fault(peer, frame.fault, 10s);
}

// Kills (SIGKILL) or freezes (SIGSTOP) the played peer (`whom`, as a failure names it); the
// program must then exit non-zero within 10 s, its output naming `words`.
inline void lose_peer(ForkedPeer& peer, int sig, Program& p, const std::string& whom,
                      const std::vector<std::string>& words) {
  using namespace std::chrono_literals;
  peer.signal(sig);
  expect_exit(p, false, 10s, std::string(sig == SIGKILL ? "kill -9" : "SIGSTOP") + " of " + whom);
  expect_output_names(p, words);
}

}  // namespace plexus::conform

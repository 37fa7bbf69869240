// What plexus-conform needs to judge another implementation: a raw ZeroMQ socket that speaks
// the codec but can mangle any frame before it leaves (docs/protocol.md §3, §5, §6), the
// program under test as a child process with its output in a log, and a peer played in a
// forked process so that it can be killed (-9) or frozen (SIGSTOP) like a real one.
#pragma once
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"
#include "plexus/transport/curve.hpp"

namespace plexus::conform {

using std::chrono::milliseconds;

// A case's verdict: thrown with the reason of the failure.
struct Fail : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Frames as they go on the wire (after the routing id), for mangling.
using RawFrames = std::vector<std::vector<std::byte>>;
void put_u16(RawFrames& f, std::size_t offset, std::uint16_t v);  // into frame 0, little-endian
void put_u64(RawFrames& f, std::size_t offset, std::uint64_t v);

// Offsets of the header fields (docs/protocol.md §3.1).
inline constexpr std::size_t major_at = 4, minor_at = 6, type_at = 8, session_at = 16, sequence_at = 24;

struct Incoming {
  std::string from;
  std::optional<protocol::Message> message;  // decoded and checked
  std::string refusal;                       // why it was not (decode or channel error)
};

// One socket of the tool: a DEALER with a routing id that plays a participant, or a bound
// ROUTER that plays the coupler and talks to one participant. Stamps session and sequence
// like the real transport (protocol::Channel), so a case mangles only what it means to.
class RawPeer {
 public:
  static RawPeer dealer(zmq::context_t& context, const std::string& endpoint, const std::string& role,
                        const std::optional<transport::CurveClient>& curve = {});
  // With `curve`, a CURVE server with that key pair (no ZAP handler: any client key is let in).
  static RawPeer router(zmq::context_t& context, const std::string& endpoint, std::uint64_t session,
                        const std::string& participant, const std::optional<transport::CurveKeyPair>& curve = {});
  void send(const protocol::Message& m, const std::function<void(RawFrames&)>& mangle = {});
  // The next message, or nullopt after `timeout`.
  std::optional<Incoming> receive(milliseconds timeout);
  // The next message of `type` within `timeout`, skipping others; throws Fail naming what came.
  protocol::Message expect(protocol::MessageType type, milliseconds timeout, const std::string& during);
  std::uint64_t session() const { return channel_.session(); }

 private:
  RawPeer(zmq::socket_t socket, std::string peer, protocol::Channel channel, bool router);
  zmq::socket_t socket_;
  std::string peer_;  // the participant a ROUTER talks to
  protocol::Channel channel_;
  bool router_;
};

// The program under test, started with its stdout and stderr in `log`.
class Program {
 public:
  Program(const std::vector<std::string>& argv, const std::filesystem::path& log);
  ~Program();  // kills it if it still runs
  Program(const Program&) = delete;
  Program& operator=(const Program&) = delete;
  // The exit status (or 128 + signal) once it has exited, nullopt if it still runs at the timeout.
  std::optional<int> wait(milliseconds timeout);
  std::string output() const;
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_;
  std::filesystem::path log_;
  std::optional<int> status_;
};

// A peer played in a forked process: `body` runs there with its own ZeroMQ context and calls
// `reached()` at the point where the case will kill or stop it.
class ForkedPeer {
 public:
  explicit ForkedPeer(const std::function<void(const std::function<void()>& reached)>& body);
  ~ForkedPeer();  // SIGKILL and reap
  // True once the peer called reached() within `timeout`.
  bool wait_reached(milliseconds timeout);
  void signal(int sig);

 private:
  pid_t pid_;
  int pipe_fd_;
};

// Judgements shared by the cases.
void expect_exit(Program& p, bool zero, milliseconds within, const std::string& what);
void expect_output_names(const Program& p, const std::vector<std::string>& words);
void expect_error_fault(RawPeer& peer, const std::string& fault, milliseconds within);
// The same, and its reason names every one of `words` (a field, an index, a section).
protocol::ErrorReport expect_error_naming(RawPeer& peer, const std::string& fault, const std::vector<std::string>& words,
                                          milliseconds within);

}  // namespace plexus::conform

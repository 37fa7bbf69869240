// The ZeroMQ transport: a ROUTER in the coupler, a DEALER in each participant whose routing
// id is its role (docs/protocol.md §2). Polls with timeouts; ZeroMQ heartbeats and a socket
// monitor report lost peers; finite linger; optional CURVE with a ZAP allow-list.
#pragma once
#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include <zmq.hpp>

#include "plexus/transport/curve.hpp"
#include "plexus/transport/endpoint.hpp"

namespace plexus::transport {

struct Liveness {
  std::chrono::milliseconds heartbeat_interval{1000};  // ZMQ_HEARTBEAT_IVL
  std::chrono::milliseconds heartbeat_timeout{10000};  // ZMQ_HEARTBEAT_TIMEOUT: silence that drops a peer
  std::chrono::milliseconds heartbeat_ttl{10000};      // ZMQ_HEARTBEAT_TTL: asks the peer to do the same
  std::chrono::milliseconds linger{1000};              // ZMQ_LINGER on close
};

struct RouterOptions {
  std::uint64_t session = 0;  // 0: a new random session id
  Liveness liveness;
  protocol::Limits limits;
  std::optional<CurveServer> curve;  // off by default
  // Without CURVE, binding anything but inproc://, ipc:// or a loopback tcp:// address is
  // refused unless this is set.
  bool allow_plaintext_network = false;
};

struct DealerOptions {
  Liveness liveness;
  protocol::Limits limits;
  std::optional<CurveClient> curve;
};

// Keeps freed megabyte message buffers in the process instead of returning them to the system.
// glibc serves allocations above its mmap threshold with fresh mappings and unmaps them on free,
// so every received node array (ZeroMQ's buffer, then the aligned copy) pays its page faults
// again: measured with ten 2562-node cells, 12 ms of a coupled step versus 1.4 ms with the buffers
// kept (bench/bench_coupling.cpp). Call once at the start of a program that exchanges node data.
void keep_message_buffers_mapped();

// True for inproc://, ipc://, tcp://127.x.x.x, tcp://localhost and tcp://[::1].
bool is_local_endpoint(const std::string& endpoint);

// The address ZeroMQ can bind for `endpoint`: tcp://localhost:PORT becomes tcp://127.0.0.1:PORT
// (ZeroMQ binds interfaces and addresses, not host names; docs/protocol.md 8 lists localhost as
// local). Participants keep connecting to tcp://localhost:PORT, which ZeroMQ resolves.
std::string bind_address(const std::string& endpoint);

// Counts borrowed frames that ZeroMQ has not released yet.
using ReleaseCounter = std::shared_ptr<std::atomic<std::size_t>>;

// The coupler's socket. Binds `endpoint` ("tcp://127.0.0.1:*" picks a free port; see
// endpoint()). With CURVE it binds the context's ZAP handler, answered inside poll(): only
// one CURVE router per context; a refused key comes out of poll() as PeerLost naming the key
// and the address (the connection never reaches the message loop).
// ZMQ_MAXMSGSIZE is options.limits.max_frame_bytes: ZeroMQ drops a connection that sends a
// longer frame before it is held in memory (docs/protocol.md 3.5).
// Events carry the connection (ZMQ_SRCFD + 1) and the peer's address ("Peer-Address").
class ZmqRouter final : public Endpoint {
 public:
  ZmqRouter(zmq::context_t& context, const std::string& endpoint, RouterOptions options = {});
  ~ZmqRouter() override;
  const std::string& role() const override { return coupler_role; }
  void send(const std::string& to, const protocol::Message& message) override;
  std::optional<Event> poll(std::chrono::milliseconds timeout) override;
  bool wait_released(std::chrono::milliseconds timeout) override;

  std::string endpoint() const;  // the bound address, with the port chosen
  std::uint64_t session() const { return session_; }

 private:
  std::optional<Event> read_message();
  std::optional<Event> read_monitor();
  void answer_zap();
  std::deque<Event> pending_;  // events found while answering ZAP, returned by the next poll()
  std::set<std::string> refused_reported_;  // refused keys and addresses reported so far

  RouterOptions options_;
  std::uint64_t session_;
  zmq::socket_t socket_, monitor_;
  std::optional<zmq::socket_t> zap_;
  std::map<std::string, protocol::Channel> channels_;
  std::map<std::string, std::uint64_t> last_step_;
  std::map<int, std::string> peer_of_fd_;  // from ZMQ_SRCFD of received messages
  std::map<std::string, int> fd_of_peer_;  // the connection a routing id spoke on last
  std::string ipc_path_;  // the socket file of an ipc:// endpoint, removed with the router
  ReleaseCounter borrowed_;
  bool in_place_;  // arrays decoded in their received frames: not over inproc://, where a frame is
                   // the sender's own (possibly borrowed) memory
};

// A participant's socket, connected to the coupler's endpoint with routing id `role`.
class ZmqDealer final : public Endpoint {
 public:
  ZmqDealer(zmq::context_t& context, const std::string& endpoint, std::string role, DealerOptions options = {});
  ~ZmqDealer() override;
  const std::string& role() const override { return role_; }
  // `to` must be "coupler".
  void send(const std::string& to, const protocol::Message& message) override;
  std::optional<Event> poll(std::chrono::milliseconds timeout) override;
  bool wait_released(std::chrono::milliseconds timeout) override;
  std::uint64_t session() const { return channel_.session(); }  // 0 until the WELCOME

 private:
  std::optional<Event> read_monitor();

  std::string role_;
  DealerOptions options_;
  zmq::socket_t socket_, monitor_;
  protocol::Channel channel_;
  std::optional<std::uint64_t> last_step_;
  bool auth_reported_ = false;
  ReleaseCounter borrowed_;
  bool in_place_;  // as in ZmqRouter
};

}  // namespace plexus::transport

#include "plexus/transport/zmq_endpoint.hpp"

#include <malloc.h>

#include <cstring>
#include <filesystem>
#include <system_error>
#include <thread>
#include <vector>

#include <zmq.h>

#include "plexus/protocol/messages.hpp"
#include "receive.hpp"

namespace plexus::transport {

void keep_message_buffers_mapped() {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);  // serve buffers up to 1 GiB from the heap ...
  mallopt(M_TRIM_THRESHOLD, 1 << 30);  // ... and keep up to 1 GiB of freed heap for reuse
}


namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

void apply(zmq::socket_t& socket, const Liveness& liveness) {
  socket.set(zmq::sockopt::heartbeat_ivl, static_cast<int>(liveness.heartbeat_interval.count()));
  socket.set(zmq::sockopt::heartbeat_timeout, static_cast<int>(liveness.heartbeat_timeout.count()));
  socket.set(zmq::sockopt::heartbeat_ttl, static_cast<int>(liveness.heartbeat_ttl.count()));
  socket.set(zmq::sockopt::linger, static_cast<int>(liveness.linger.count()));
}

// A PAIR socket receiving the events of `socket` (zmq_socket_monitor).
zmq::socket_t monitor(zmq::context_t& context, zmq::socket_t& socket, int events) {
  static std::atomic<unsigned> counter{0};
  const std::string address = "inproc://plexus-monitor-" + std::to_string(counter++);
  if (zmq_socket_monitor(socket.handle(), address.c_str(), events) != 0) {
    throw plexus::Error(std::string("cannot monitor a ZeroMQ socket: ") + zmq_strerror(zmq_errno()),
                        "check the libzmq installation (4.3 or later)");
  }
  zmq::socket_t pair(context, zmq::socket_type::pair);
  pair.set(zmq::sockopt::linger, 0);
  pair.connect(address);
  return pair;
}

struct MonitorEvent {
  std::uint16_t event = 0;
  std::int32_t value = 0;  // the file descriptor, or an error/status code
};

std::optional<MonitorEvent> read_event(zmq::socket_t& pair) {
  zmq::message_t head, address;
  if (!pair.recv(head, zmq::recv_flags::dontwait)) return std::nullopt;
  if (head.more()) (void)pair.recv(address, zmq::recv_flags::dontwait);
  if (head.size() < 6) return std::nullopt;
  MonitorEvent e;
  std::memcpy(&e.event, head.data(), 2);  // local inproc socket: host byte order
  std::memcpy(&e.value, static_cast<const char*>(head.data()) + 2, 4);
  return e;
}

void stop_monitor(zmq::socket_t& socket) { zmq_socket_monitor(socket.handle(), nullptr, 0); }

// A frame referring to the field's payload without copying it (see endpoint.hpp).
zmq::message_t frame_of(const protocol::Field& field, const ReleaseCounter& borrowed) {
  const auto bytes = field.bytes();
  if (bytes.empty()) return zmq::message_t();
  void* data = const_cast<std::byte*>(bytes.data());
  if (field.owner()) {
    auto* keep = new std::shared_ptr<const void>(field.owner());
    return zmq::message_t(data, bytes.size(),
                          [](void*, void* hint) { delete static_cast<std::shared_ptr<const void>*>(hint); }, keep);
  }
  auto* keep = new ReleaseCounter(borrowed);
  ++**keep;
  return zmq::message_t(data, bytes.size(),
                        [](void*, void* hint) {
                          auto* counter = static_cast<ReleaseCounter*>(hint);
                          --**counter;
                          delete counter;
                        },
                        keep);
}

std::vector<zmq::message_t> frames_of(const protocol::Message& message, protocol::Channel& channel,
                                      const ReleaseCounter& borrowed) {
  protocol::Header header = message.header;
  channel.stamp(header);
  protocol::Message stamped{header, message.fields, message.map};  // fields: views, not copies
  const protocol::Frames encoded = protocol::encode(stamped);
  std::vector<zmq::message_t> out;
  out.emplace_back(encoded.header.data(), encoded.header.size());
  out.emplace_back(encoded.meta.data(), encoded.meta.size());
  for (const auto& field : message.fields) out.push_back(frame_of(field, borrowed));
  return out;
}

void send_all(zmq::socket_t& socket, std::vector<zmq::message_t>& frames, const std::string& to,
              const protocol::Message& message) {
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto flags = i + 1 < frames.size() ? zmq::send_flags::sndmore | zmq::send_flags::dontwait
                                             : zmq::send_flags::dontwait;
    if (!socket.send(frames[i], flags)) {
      throw plexus::Error("cannot send " + std::string(protocol::name(message.type())) + " to " + to +
                              ": its send queue is full",
                          "the peer has stopped reading; check that it is alive (heartbeat timeout)");
    }
  }
}

bool wait_zero(const ReleaseCounter& counter, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  // ZeroMQ releases a frame right after writing it, so this rarely waits at all; short sleeps
  // (not spinning: the solvers need the cores) keep a wait from costing a whole millisecond.
  while (counter->load() != 0) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  return true;
}

// The parts of one multipart message, shared by the arrays decoded from them in place.
using Parts = std::vector<zmq::message_t>;
std::shared_ptr<Parts> receive_parts(zmq::socket_t& socket) {
  auto parts = std::make_shared<Parts>();
  do {
    zmq::message_t part;
    if (!socket.recv(part, zmq::recv_flags::dontwait)) break;
    parts->push_back(std::move(part));
  } while (parts->back().more());
  return parts;
}

bool opens_conversation(const std::vector<std::span<const std::byte>>& frames) {
  try {
    const protocol::Header h = protocol::decode_header(frames.at(0));
    return h.type == protocol::MessageType::hello && h.sequence == 0;
  } catch (const std::exception&) {
    return false;  // refused by to_event, with the reason
  }
}

milliseconds remaining(Clock::time_point deadline) {
  return std::max(milliseconds(0), std::chrono::duration_cast<milliseconds>(deadline - Clock::now()));
}

}  // namespace

bool is_local_endpoint(const std::string& endpoint) {
  if (endpoint.starts_with("inproc://") || endpoint.starts_with("ipc://")) return true;
  for (const char* prefix : {"tcp://127.", "tcp://localhost:", "tcp://[::1]:"}) {
    if (endpoint.starts_with(prefix)) return true;
  }
  return false;
}

std::string bind_address(const std::string& endpoint) {
  const std::string localhost = "tcp://localhost:";
  if (endpoint.starts_with(localhost)) return "tcp://127.0.0.1:" + endpoint.substr(localhost.size());
  return endpoint;
}

// ---------------------------------------------------------------------------------------
ZmqRouter::ZmqRouter(zmq::context_t& context, const std::string& endpoint, RouterOptions options)
    : options_(std::move(options)),
      session_(options_.session != 0 ? options_.session : protocol::new_session_id()),
      socket_(context, zmq::socket_type::router),
      borrowed_(std::make_shared<std::atomic<std::size_t>>(0)),
      in_place_(!endpoint.starts_with("inproc://")) {
  if (!options_.curve && !options_.allow_plaintext_network && !is_local_endpoint(endpoint)) {
    throw plexus::Error("refusing to bind " + endpoint + " without CURVE encryption: it is reachable from the network",
                        "enable coupling.security (CURVE keys), bind a loopback address, or allow plaintext explicitly");
  }
  apply(socket_, options_.liveness);
  socket_.set(zmq::sockopt::router_mandatory, true);
  // No frame longer than the limit is ever held: ZeroMQ closes the connection instead.
  socket_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(options_.limits.max_frame_bytes));
  // At most this many messages of one connection wait unread: a participant has a few in flight,
  // a flooding stranger is held back by TCP instead of in the coupler's memory (docs/protocol.md 3.5).
  socket_.set(zmq::sockopt::rcvhwm, 64);
  if (options_.curve) {
    zap_.emplace(context, zmq::socket_type::rep);
    zap_->set(zmq::sockopt::linger, 0);
    try {
      zap_->bind("inproc://zeromq.zap.01");
    } catch (const zmq::error_t& e) {
      throw plexus::Error(std::string("cannot bind the ZAP handler: ") + e.what(),
                          "use one CURVE coupler per ZeroMQ context");
    }
    socket_.set(zmq::sockopt::zap_domain, "plexus");
    socket_.set(zmq::sockopt::curve_server, true);
    socket_.set(zmq::sockopt::curve_secretkey, options_.curve->keys.secret_key);
  }
  try {
    socket_.bind(bind_address(endpoint));
  } catch (const zmq::error_t& e) {
    throw plexus::Error("cannot bind the coupler to " + endpoint + ": " + e.what(),
                        "choose a free port (or ':*' for any) in coupling.endpoint");
  }
  if (endpoint.starts_with("ipc://")) ipc_path_ = endpoint.substr(6);
  monitor_ = monitor(context, socket_, ZMQ_EVENT_DISCONNECTED);
}

// libzmq removes an ipc socket file from its I/O thread, which a coupler that exits right after
// its run never lets happen: the file is removed here, so that a finished run leaves none behind.
ZmqRouter::~ZmqRouter() {
  stop_monitor(socket_);
  if (!ipc_path_.empty()) {
    std::error_code ignored;
    std::filesystem::remove(ipc_path_, ignored);
  }
}

std::string ZmqRouter::endpoint() const { return socket_.get(zmq::sockopt::last_endpoint); }

void ZmqRouter::send(const std::string& to, const protocol::Message& message) {
  auto& channel = channels_.try_emplace(to, session_).first->second;
  std::vector<zmq::message_t> frames;
  frames.emplace_back(to.data(), to.size());
  for (auto& f : frames_of(message, channel, borrowed_)) frames.push_back(std::move(f));
  try {
    send_all(socket_, frames, to, message);
  } catch (const zmq::error_t& e) {
    throw plexus::Error("cannot send " + std::string(protocol::name(message.type())) + " to " + to + ": " +
                            (e.num() == EHOSTUNREACH ? std::string("no such peer is connected") : e.what()),
                        "start the participant with role '" + to + "' and wait for its HELLO before sending to it");
  }
}

std::optional<Event> ZmqRouter::poll(milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    std::vector<zmq::pollitem_t> items = {{socket_.handle(), 0, ZMQ_POLLIN, 0}, {monitor_.handle(), 0, ZMQ_POLLIN, 0}};
    if (zap_) items.push_back({zap_->handle(), 0, ZMQ_POLLIN, 0});
    if (!pending_.empty()) {
      Event e = std::move(pending_.front());
      pending_.pop_front();
      return e;
    }
    zmq::poll(items, remaining(deadline));
    if (zap_ && (items[2].revents & ZMQ_POLLIN)) answer_zap();
    if (!pending_.empty()) continue;
    if (items[1].revents & ZMQ_POLLIN) {
      if (auto e = read_monitor()) return e;
    }
    if (items[0].revents & ZMQ_POLLIN) {
      if (auto e = read_message()) return e;
    }
    if (Clock::now() >= deadline) return std::nullopt;
  }
}

std::optional<Event> ZmqRouter::read_message() {
  const auto shared_parts = receive_parts(socket_);
  const Parts& parts = *shared_parts;
  if (parts.size() < 2) return std::nullopt;
  std::string from = parts[0].to_string();
  const int fd = zmq_msg_get(parts[1].handle(), ZMQ_SRCFD);
  if (fd >= 0) {
    // One connection per routing id: forget the one it spoke on before (gone, its disconnect
    // perhaps read before its last messages), so that a later connection given that descriptor
    // is not taken for this routing id when it closes.
    if (auto before = fd_of_peer_.find(from); before != fd_of_peer_.end() && before->second != fd)
      if (auto p = peer_of_fd_.find(before->second); p != peer_of_fd_.end() && p->second == from) peer_of_fd_.erase(p);
    if (auto p = peer_of_fd_.find(fd); p != peer_of_fd_.end() && p->second != from)
      if (auto other = fd_of_peer_.find(p->second); other != fd_of_peer_.end() && other->second == fd)
        fd_of_peer_.erase(other);
    peer_of_fd_[fd] = from;
    fd_of_peer_[from] = fd;
  }
  std::vector<std::span<const std::byte>> frames;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    frames.emplace_back(static_cast<const std::byte*>(parts[i].data()), parts[i].size());
  }
  // A HELLO of sequence 0 opens a conversation (docs/protocol.md 5): the routing id starts afresh
  // in both directions. An earlier connection with that id (a stranger that left) may have left a
  // sequence behind: its disconnect can be read before its last messages, and then nothing clears
  // what they set.
  if (opens_conversation(frames)) {
    channels_.erase(from);
    last_step_.erase(from);
  }
  auto& channel = channels_.try_emplace(from, session_).first->second;
  std::optional<std::uint64_t> step;
  Event event = detail::to_event(from, frames, channel, options_.limits, step,
                                 in_place_ ? shared_parts : nullptr);
  if (step) last_step_[from] = *step;
  const char* address = zmq_msg_gets(parts[1].handle(), "Peer-Address");
  std::visit(
      [&](auto& e) {
        e.connection = fd >= 0 ? static_cast<Connection>(fd) + 1 : 0;
        if (address) e.address = address;
      },
      event);
  return event;
}

std::optional<Event> ZmqRouter::read_monitor() {
  const auto event = read_event(monitor_);
  if (!event || event->event != ZMQ_EVENT_DISCONNECTED) return std::nullopt;
  const auto peer = peer_of_fd_.find(event->value);
  if (peer == peer_of_fd_.end()) return std::nullopt;  // never spoke: nothing was lost
  PeerLost lost{peer->second, std::nullopt, "disconnected", 0, {}};
  lost.connection = static_cast<Connection>(event->value) + 1;
  if (auto step = last_step_.find(lost.peer); step != last_step_.end()) lost.last_step = step->second;
  // The conversation ends with the connection it is held on, not with another that once had the id.
  if (auto current = fd_of_peer_.find(lost.peer); current != fd_of_peer_.end() && current->second == event->value) {
    channels_.erase(lost.peer);
    last_step_.erase(lost.peer);
    fd_of_peer_.erase(current);
  }
  peer_of_fd_.erase(peer);
  return lost;
}

// ZAP (RFC 27): allow a CURVE client whose public key is on the allow-list.
void ZmqRouter::answer_zap() {
  std::vector<zmq::message_t> request;
  do {
    zmq::message_t part;
    if (!zap_->recv(part, zmq::recv_flags::dontwait)) return;
    request.push_back(std::move(part));
  } while (request.back().more());
  if (request.size() < 6) return;
  bool allowed = false;
  if (request[5].to_string() == "CURVE" && request.size() >= 7 && request[6].size() == 32) {
    char key[41];
    zmq_z85_encode(key, static_cast<const std::uint8_t*>(request[6].data()), 32);
    for (const auto& k : options_.curve->allowed_clients) allowed = allowed || k == key;
  }
  if (!allowed) {
    // Logged by the coupler (it comes out of poll() as PeerLost): which key, from where.
    PeerLost refused;
    refused.address = request[3].to_string();  // the client's IP address over tcp://, else empty
    refused.peer = "an unauthenticated connection";
    refused.cause = request[5].to_string() != "CURVE"
                        ? "authentication refused: mechanism " + printable_id(request[5].to_string()) + ", not CURVE"
                        : "authentication refused: CURVE public key " +
                              (request.size() >= 7 && request[6].size() == 32
                                   ? [&] {
                                       char key[41];
                                       zmq_z85_encode(key, static_cast<const std::uint8_t*>(request[6].data()), 32);
                                       return std::string(key);
                                     }()
                                   : std::string("(malformed)")) +
                              " from " + (refused.address.empty() ? std::string("an unknown address") : refused.address) +
                              " is not on the coupler's allow-list";
    // Once per key and address: libzmq retries the handshake of a refused client.
    if (refused_reported_.size() > 1024) refused_reported_.clear();
    if (refused_reported_.insert(refused.cause).second) pending_.push_back(std::move(refused));
  }
  const std::string status = allowed ? "200" : "400";
  const std::string text = allowed ? "OK" : "public key not on the coupler's allow-list";
  std::vector<zmq::message_t> reply;
  reply.emplace_back(std::string_view("1.0"));
  reply.push_back(std::move(request[1]));
  reply.emplace_back(std::string_view(status));
  reply.emplace_back(std::string_view(text));
  reply.emplace_back();
  reply.emplace_back();
  for (std::size_t i = 0; i < reply.size(); ++i) {
    zap_->send(reply[i], i + 1 < reply.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  }
}

bool ZmqRouter::wait_released(milliseconds timeout) { return wait_zero(borrowed_, timeout); }

// ---------------------------------------------------------------------------------------
ZmqDealer::ZmqDealer(zmq::context_t& context, const std::string& endpoint, std::string role, DealerOptions options)
    : role_(std::move(role)),
      options_(std::move(options)),
      socket_(context, zmq::socket_type::dealer),
      borrowed_(std::make_shared<std::atomic<std::size_t>>(0)),
      in_place_(!endpoint.starts_with("inproc://")) {
  if (role_.empty() || role_ == coupler_role || role_.size() > 255) {
    throw plexus::Error("invalid participant role '" + role_ + "'",
                        "use 'fluid' or 'membrane/<index>' (1-255 characters, not 'coupler')");
  }
  apply(socket_, options_.liveness);
  socket_.set(zmq::sockopt::routing_id, role_);
  if (options_.curve) {
    socket_.set(zmq::sockopt::curve_serverkey, options_.curve->server_public_key);
    socket_.set(zmq::sockopt::curve_publickey, options_.curve->keys.public_key);
    socket_.set(zmq::sockopt::curve_secretkey, options_.curve->keys.secret_key);
  }
  monitor_ = monitor(context, socket_,
                     ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL);
  try {
    socket_.connect(endpoint);
  } catch (const zmq::error_t& e) {
    throw plexus::Error("cannot connect " + role_ + " to " + endpoint + ": " + e.what(),
                        "pass the coupler's endpoint as printed by the coupler (e.g. tcp://host:port)");
  }
}

ZmqDealer::~ZmqDealer() { stop_monitor(socket_); }

void ZmqDealer::send(const std::string& to, const protocol::Message& message) {
  if (to != coupler_role) {
    throw plexus::Error(role_ + " cannot send to '" + to + "': participants talk only to the coupler",
                        "send to transport::coupler_role; the coupler routes data between participants");
  }
  auto frames = frames_of(message, channel_, borrowed_);
  send_all(socket_, frames, to, message);
}

std::optional<Event> ZmqDealer::poll(milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}, {monitor_.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 2, remaining(deadline));
    if (items[1].revents & ZMQ_POLLIN) {
      if (auto e = read_monitor()) return e;
    }
    if (items[0].revents & ZMQ_POLLIN) {
      const auto parts = receive_parts(socket_);
      if (!parts->empty()) {
        std::vector<std::span<const std::byte>> frames;
        for (const auto& p : *parts) frames.emplace_back(static_cast<const std::byte*>(p.data()), p.size());
        std::optional<std::uint64_t> step;
        Event event = detail::to_event(coupler_role, frames, channel_, options_.limits, step,
                                       in_place_ ? parts : nullptr);
        if (step) last_step_ = step;
        return event;
      }
    }
    if (Clock::now() >= deadline) return std::nullopt;
  }
}

std::optional<Event> ZmqDealer::read_monitor() {
  const auto event = read_event(monitor_);
  if (!event) return std::nullopt;
  if (event->event == ZMQ_EVENT_DISCONNECTED) return PeerLost{coupler_role, last_step_, "disconnected", 0, {}};
  if (auth_reported_) return std::nullopt;  // libzmq retries the handshake; report it once
  auth_reported_ = true;
  if (event->event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) {
    return PeerLost{coupler_role, last_step_,
                    "authentication refused (ZAP status " + std::to_string(event->value) +
                        "): the coupler's allow-list lacks this participant's CURVE public key",
                    0, {}};
  }
  return PeerLost{coupler_role, last_step_,
                  "handshake failed (protocol error " + std::to_string(event->value) +
                      "): CURVE is enabled on one side only, or the coupler's public key is wrong",
                  0, {}};
}

bool ZmqDealer::wait_released(milliseconds timeout) { return wait_zero(borrowed_, timeout); }

}  // namespace plexus::transport

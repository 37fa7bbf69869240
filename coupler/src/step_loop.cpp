#include "plexus/coupler/step_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <set>

#include "plexus/io/checkpoint.hpp"
#include "plexus/io/files.hpp"
#include "plexus/io/manifest.hpp"

namespace plexus::coupler {

using protocol::MessageType;
namespace fs = std::filesystem;
using clock_type = std::chrono::steady_clock;

namespace {

std::string seconds_text(std::chrono::milliseconds ms) { return std::to_string(ms.count() / 1000.0) + " s"; }

// A byte count as [coupling] max_frame is written: "1 MiB", "1.5 GiB", "70000 B".
std::string size_text(std::size_t bytes) {
  const char* units[] = {"GiB", "MiB", "KiB"};
  double scale = 1073741824.0;
  for (const char* u : units) {
    if (static_cast<double>(bytes) >= scale) {
      char text[48];
      std::snprintf(text, sizeof text, "%.4g %s", static_cast<double>(bytes) / scale, u);
      return text;
    }
    scale /= 1024;
  }
  return std::to_string(bytes) + " B";
}

// True when an event at step n (time t) is due for an interval in seconds or in steps.
bool due(std::uint64_t n, double t, double dt, double interval, std::int64_t every) {
  if (every > 0) return n % static_cast<std::uint64_t>(every) == 0;
  if (interval > 0) return std::floor((t + 0.5 * dt) / interval) > std::floor((t - 0.5 * dt) / interval);
  return false;
}

// The sender of an event: routing id, connection and address.
struct Sender {
  const std::string& id;
  transport::Connection connection;
  const std::string& address;
};
Sender sender_of(const transport::Event& event) {
  return std::visit(
      [](const auto& e) -> Sender {
        if constexpr (std::is_same_v<std::decay_t<decltype(e)>, transport::PeerLost>)
          return {e.peer, e.connection, e.address};
        else
          return {e.from, e.connection, e.address};
      },
      event);
}

// The text of a key of a participant's ERROR or ABORT, or a stand-in when it is missing: a
// malformed ABORT still ends the run and tells everyone (docs/protocol.md 6).
std::string text_or(const protocol::Message& m, std::string_view key, const std::string& missing) {
  return m.map.text(key).value_or(missing);
}

// The bytes a queued message holds: its arrays and the values of its map.
std::size_t held_bytes(const protocol::Message& m) {
  std::size_t n = protocol::header_bytes;
  for (const auto& f : m.fields) n += f.bytes().size();
  for (const auto& [key, value] : m.map.entries()) {
    n += key.size() + 16;
    if (auto* t = std::get_if<std::string>(&value)) n += t->size();
    if (auto* b = std::get_if<std::vector<std::byte>>(&value)) n += b->size();
  }
  return n;
}

// Replies and log lines about strangers (docs/protocol.md 4.1.1): per routing id at most this
// many per second, and at most this many per second over all strangers.
constexpr int told_per_stranger = 3, told_per_second = 10;
constexpr std::size_t strangers_kept = 256;
constexpr std::size_t control_bytes = 64 * 1024;  // a control message's allowance in a queue

}  // namespace

StepLoop::StepLoop(transport::Endpoint& endpoint, LoopSettings settings)
    : endpoint_(endpoint), settings_(std::move(settings)), entry_(endpoint) {
  if (settings_.session == 0)
    throw Error("the coupler's session id is 0, which participants take for \"no session yet\"",
                "give the transport's session id (transport::ZmqRouter::session(), never 0) in LoopSettings");
  for (const auto& p : settings_.participants) {
    if (p.role == "fluid") fluid_ = true;
    else membranes_.push_back(p.role);
  }
}

bool StepLoop::from_participant(const transport::Event& event) const {
  const Sender s = sender_of(event);
  const auto it = welcomed_.find(s.id);
  // Connection 0: the transport does not know it (inproc://); the routing id decides alone.
  return it != welcomed_.end() && (it->second == 0 || s.connection == 0 || it->second == s.connection);
}

bool StepLoop::may_tell_stranger(const std::string& from) {
  const auto now = clock_type::now();
  if (strangers_.size() >= strangers_kept && !strangers_.count(from)) strangers_.clear();
  for (StrangerBudget* b : {&strangers_[from], &all_strangers_})
    if (now - b->window >= std::chrono::seconds(1)) {
      b->window = now;
      b->told = 0;
    }
  StrangerBudget& mine = strangers_[from];
  if (mine.told >= told_per_stranger || all_strangers_.told >= told_per_second) {
    ++mine.dropped;
    ++all_strangers_.dropped;
    return false;
  }
  ++mine.told;
  ++all_strangers_.told;
  return true;
}

// Best effort: a stranger that does not read, or is gone, does not concern the run.
void StepLoop::reply_to_stranger(const std::string& from, const std::string& address, const protocol::ErrorReport& r,
                                 const std::string& what) {
  if (!may_tell_stranger(from)) return;
  std::string sent = "ERROR sent";
  try {
    endpoint_.send(from, protocol::make_error(r));
  } catch (const std::exception&) {
    sent = "no ERROR sent (it does not read or is gone)";
  }
  auto& dropped = strangers_[from].dropped;
  std::cerr << "coupler: ignored " << what << " from " << transport::describe_peer(from, address)
            << ", not a participant of this run: " << r.reason << "; " << sent
            << (dropped ? " (" + std::to_string(dropped) + " more from it ignored unlogged)" : std::string()) << "\n";
  dropped = 0;
}

void StepLoop::stranger(const transport::Event& event, const std::string& during) {
  const Sender s = sender_of(event);
  const std::string id = transport::printable_id(s.id);
  // Why a routing id of the scene is not a participant here.
  std::string why = "a connection that has not completed HELLO/WELCOME takes no part in the run (docs/protocol.md 4.1.1)";
  if (welcomed_.count(s.id)) why = "the role '" + id + "' was welcomed on another connection";
  if (const auto* lost = std::get_if<transport::PeerLost>(&event)) {
    if (may_tell_stranger(s.id))
      std::cerr << "coupler: " << (lost->cause.starts_with("authentication") ? "refused a connection" : "ignored")
                << " " << during << ": " << lost->describe()
                << (s.address.empty() ? std::string() : " (" + transport::printable_id(s.address) + ")")
                << (lost->cause.starts_with("authentication") ? "" : ", not a participant of this run") << "\n";
    return;
  }
  if (const auto* rejected = std::get_if<transport::Rejected>(&event)) {
    protocol::ErrorReport r = protocol::report(rejected->error, transport::coupler_role, id);
    reply_to_stranger(s.id, s.address, r, "a refused message (" + r.fault + ") " + during);
    return;
  }
  const auto& received = std::get<transport::Received>(event);
  const MessageType type = received.message.type();
  const std::string type_name(protocol::name(type));
  if (type == MessageType::error || type == MessageType::abort || type == MessageType::bye) {
    if (may_tell_stranger(s.id))
      std::cerr << "coupler: dropped " << type_name << " " << during << " from " << transport::describe_peer(s.id, s.address)
                << ", not a participant of this run (" << why << ")\n";
    return;
  }
  protocol::ErrorReport r{transport::coupler_role, id, "unexpected_type", type_name,
                          type == MessageType::hello ? "no HELLO while the run is under way with all its participants"
                                                     : "HELLO, then CONFIG after WELCOME",
                          type_name, ""};
  r.reason = "coupler refused " + type_name + " from '" + id + "' (unexpected_type): " + why;
  reply_to_stranger(s.id, s.address, r, type_name + " " + during);
}

void StepLoop::admit(const transport::Received& received, std::map<std::string, const ParticipantPlan*>& waiting) {
  const protocol::Message& m = received.message;
  const std::string id = transport::printable_id(received.from);
  auto refuse = [&](protocol::ErrorReport r) {
    if (r.reason.empty())
      r.reason = "coupler refused HELLO from '" + id + "' (" + r.fault + "): expected " + r.expected + ", got " + r.got;
    if (waiting.count(received.from)) refused_[received.from] = r.reason;
    reply_to_stranger(received.from, received.address, r, "HELLO");
  };
  protocol::Hello hello;
  try {
    hello = protocol::read_hello(m);
  } catch (const protocol::DecodeError& e) {
    return refuse(protocol::report(e, transport::coupler_role, id));
  }
  // The map's version must agree with the header's (docs/protocol.md 7): a HELLO whose header
  // says 1.x and whose map says 2 comes from a confused or forged peer.
  const auto major = m.map.integer("protocol_major");
  if (!major || *major != protocol::version_major) {
    const std::string expected = "protocol_major " + std::to_string(protocol::version_major) + " as in its header (" +
                                 std::to_string(m.header.major) + "." + std::to_string(m.header.minor) +
                                 "; this build speaks " + std::to_string(protocol::version_major) + "." +
                                 std::to_string(protocol::version_minor) + ")";
    return refuse({"coupler", id, major ? "major_mismatch" : "missing_key", "HELLO", expected,
                   major ? "protocol_major " + std::to_string(*major) : "no integer key 'protocol_major'", ""});
  }
  auto it = waiting.find(received.from);
  if (it == waiting.end() || hello.role != received.from) {
    std::string roles;
    for (const auto& p : settings_.participants) roles += (roles.empty() ? "" : ", ") + p.role;
    const std::string role = transport::printable_id(hello.role);
    std::string reason = welcomed_.count(received.from)
                             ? "the role '" + id + "' has already joined this run"
                             : hello.role != received.from
                                   ? "its HELLO names the role '" + role + "' but its routing id is '" + id + "'"
                                   : "this scene has no participant '" + role + "' (it needs " + roles + ")";
    return refuse({"coupler", id, "unexpected_type", "HELLO", "one of the roles " + roles + " not yet joined",
                   "role " + role, "coupler refused HELLO from '" + id + "': " + reason});
  }
  const bool streamed = std::ranges::find(hello.capabilities, protocol::streamed_steps) != hello.capabilities.end();
  if (streamed) streamed_.insert(received.from);
  protocol::Welcome granted{settings_.session, it->second->config, "SI", streamed};
  if (received.from == "fluid" && settings_.exchange_interval > 1) {
    const bool can_hold =
        std::ranges::find(hello.capabilities, protocol::exchange_interval) != hello.capabilities.end();
    exchange_interval_ = can_hold ? settings_.exchange_interval : 1;
    granted.exchange_interval = exchange_interval_;
    std::cout << "coupler: " << (can_hold ? "exchanging with the membranes every " + std::to_string(exchange_interval_) +
                                                " fluid steps (exchange_interval)"
                                          : "warning: the fluid does not list the capability exchange_interval; "
                                            "exchanging every step instead of every " +
                                                std::to_string(settings_.exchange_interval))
              << "\n";
  }
  protocol::Message welcome = protocol::make_welcome(granted, it->second->attachments);
  if (restart_dir_) welcome.map.set_text("restart", *restart_dir_);
  welcome.map.set_text("run_directory", settings_.run_directory.string());
  send(received.from, welcome);
  welcomed_[received.from] = received.connection;
  refused_.erase(received.from);
  std::cout << "coupler: " << hello.role << " joined (" << transport::printable_id(hello.software_version) << ")"
            << (received.address.empty() ? std::string() : " from " + received.address) << "\n";
  waiting.erase(it);
}

// A node array (positions, forces or velocities: 24 bytes a node, one frame each) longer than
// ZMQ_MAXMSGSIZE would end the connection without a word (docs/protocol.md 3.5). The node count
// of CONFIG tells it before the first step: refused with ERROR `oversized` naming the limit.
void StepLoop::refuse_oversized_nodes(const std::string& role, std::int64_t node_count) {
  const std::size_t frame = static_cast<std::size_t>(node_count) * 3 * sizeof(double);
  if (role == "fluid" || frame <= settings_.max_frame_bytes) return;
  const std::string limit = "max_frame = " + size_text(settings_.max_frame_bytes);
  const std::string got = std::to_string(node_count) + " nodes: node arrays of " + size_text(frame) + " (" +
                          std::to_string(frame) + " bytes) a frame";
  protocol::ErrorReport r{"coupler", role, "oversized", "CONFIG", "node arrays within " + limit, got,
                          "coupler refused CONFIG from " + role + " (oversized): " + got + ", beyond " + limit +
                              " ([coupling] max_frame)"};
  try {
    endpoint_.send(role, protocol::make_error(r));
  } catch (const std::exception&) {
  }
  throw RunFault(role, 0, "announced " + got + ", beyond the coupler's " + limit,
                 "raise [coupling] max_frame to at least " + size_text(frame) + " (docs/protocol.md 3.5)");
}

void StepLoop::queue_early(const std::string& from, protocol::Message m) {
  auto& queue = early_[from];
  auto& bytes = early_bytes_[from];
  const std::size_t size = held_bytes(m);
  const auto limit = early_limit_.find(from);
  if (limit != early_limit_.end() &&
      (queue.size() + 1 > limit->second.messages || bytes + size > limit->second.bytes)) {
    const std::string expected = "at most " + std::to_string(limit->second.messages) + " messages and " +
                                 std::to_string(limit->second.bytes) + " bytes ahead of the step (from the node "
                                 "counts announced in CONFIG)";
    const std::string got = std::to_string(queue.size() + 1) + " messages, " + std::to_string(bytes + size) +
                            " bytes (the last " + std::string(protocol::name(m.type())) + " of step " +
                            std::to_string(m.header.step) + ")";
    protocol::ErrorReport r{"coupler", from, "oversized", std::string(protocol::name(m.type())), expected, got,
                            "coupler refused " + std::string(protocol::name(m.type())) + " from " + from +
                                " (oversized): expected " + expected + ", got " + got};
    try {
      endpoint_.send(from, protocol::make_error(r));
    } catch (const std::exception&) {
    }
    throw RunFault(from, current_step_, "sent more than the coupler holds for it ahead of the step: expected " +
                                            expected + ", got " + got,
                   "the participant must wait for each STEP (or VELOCITIES) before it sends the next data "
                   "(docs/protocol.md 3.5, 4.2)");
  }
  bytes += size;
  queue.push_back(std::move(m));
}

// A participant gone between two messages (killed, its socket closed before the transport
// reports it lost) is a fault of that participant at the current step.
void StepLoop::send(const std::string& to, const protocol::Message& m) {
  const auto t0 = clock_type::now();
  try {
    endpoint_.send(to, m);
    summary_.transfer_seconds += std::chrono::duration<double>(clock_type::now() - t0).count();
  } catch (const Error& e) {
    throw RunFault(to, current_step_, e.what(), "see the log of " + to);
  }
}

protocol::Message StepLoop::wait_for(const std::string& from, MessageType type, std::uint64_t step) {
  auto matches = [&](const protocol::Message& m) { return m.type() == type && m.header.step == step; };
  auto& queue = early_[from];
  if (!queue.empty()) {
    protocol::Message m = std::move(queue.front());
    queue.erase(queue.begin());
    early_bytes_[from] -= std::min(early_bytes_[from], held_bytes(m));
    if (!matches(m))
      throw RunFault(from, current_step_,
                     "sent " + std::string(protocol::name(m.type())) + " of step " + std::to_string(m.header.step) +
                         " where " + std::string(protocol::name(type)) + " of step " + std::to_string(step) + " was due",
                     "the participant does not follow the step sequence of docs/protocol.md section 4.2");
    return m;
  }
  const auto waited_from = clock_type::now();
  const auto deadline = waited_from + settings_.step_timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock_type::now());
    if (left.count() <= 0)
      throw RunFault(from, current_step_,
                     "no " + std::string(protocol::name(type)) + " within " + seconds_text(settings_.step_timeout) +
                         ": the process is frozen, hung or too slow",
                     "check that it runs (a stopped process is killed by the launcher); raise "
                     "coupling.step_timeout if its step is legitimately that slow");
    auto event = endpoint_.poll(std::min(left, std::chrono::milliseconds(200)));
    if (!event) continue;
    if (!from_participant(*event)) {
      stranger(*event, "during step " + std::to_string(current_step_));
      continue;
    }
    // ZeroMQ drops a connection whose frame exceeds ZMQ_MAXMSGSIZE and reports only the
    // disconnect (docs/protocol.md 3.5): the message says that it may have been that.
    if (auto* lost = std::get_if<transport::PeerLost>(&*event))
      throw RunFault(lost->peer, current_step_,
                     lost->describe() + " (or it sent a frame beyond max_frame = " +
                         size_text(settings_.max_frame_bytes) + ", which ZeroMQ drops with the connection)",
                     "see the log of " + lost->peer + "; if it was still running, raise [coupling] max_frame "
                     "(docs/protocol.md 3.5)");
    if (auto* rejected = std::get_if<transport::Rejected>(&*event)) {
      send(rejected->from, protocol::make_error(rejected->error, transport::coupler_role, rejected->from));
      throw RunFault(rejected->from, current_step_, std::string("sent a message the coupler refused: ") +
                                                        rejected->error.what(), rejected->error.fix());
    }
    auto& received = std::get<transport::Received>(*event);
    protocol::Message& m = received.message;
    // The origin is the sender as the coupler knows it, never the message's `origin` (docs/protocol.md 6).
    if (m.type() == MessageType::error)
      throw RunFault(received.from, current_step_, "refused a message: " + text_or(m, "reason", "(its ERROR gives no reason)"),
                     "see the log of " + received.from);
    if (m.type() == MessageType::abort)
      throw RunFault(received.from, current_step_, "aborted the run: " + text_or(m, "reason", "(its ABORT gives no reason)"),
                     "see the log of " + received.from);
    if (m.type() == MessageType::bye)
      throw RunFault(received.from, current_step_, "said BYE before the end of the run", "see its log");
    if (m.type() == MessageType::hello)
      throw RunFault(received.from, current_step_, "sent HELLO again (restarted?) during the run",
                     "a participant cannot rejoin a running session; restart the run from a checkpoint");
    if (received.from != from) {
      queue_early(received.from, std::move(m));
      continue;
    }
    summary_.wait_seconds += std::chrono::duration<double>(clock_type::now() - waited_from).count();
    if (!matches(m))
      throw RunFault(from, current_step_,
                     "sent " + std::string(protocol::name(m.type())) + " of step " + std::to_string(m.header.step) +
                         " where " + std::string(protocol::name(type)) + " of step " + std::to_string(step) + " was due",
                     "the participant does not follow the step sequence of docs/protocol.md section 4.2");
    return std::move(m);
  }
}

void StepLoop::handshake() {
  std::map<std::string, const ParticipantPlan*> waiting;
  for (const auto& p : settings_.participants) waiting[p.role] = &p;
  std::optional<std::string> restart_dir;
  double checkpoint_dt = 0;
  if (settings_.restart) try {
    // Names, checksums and steps verified (docs/output.md, "Checkpoints"); plexus run did it too.
    std::vector<std::string> roles;
    for (const auto& p : settings_.participants) roles.push_back(p.role);
    const io::VerifiedCheckpoint c = io::verify_checkpoint(
        settings_.run_directory, {settings_.scene_sha256, roles, settings_.steps, settings_.duration});
    restart_dir = c.directory.string();
    first_step_ = static_cast<std::uint64_t>(c.step);
    checkpoint_dt = c.dt;
  } catch (const Error& e) {
    throw RunFault("coupler", 0, "cannot restart: " + std::string(e.what()), e.fix());
  }
  restart_dir_ = restart_dir;
  std::map<std::string, protocol::ConfigAccepted> accepted;
  const auto deadline = clock_type::now() + settings_.connect_timeout;
  while (accepted.size() < settings_.participants.size()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock_type::now());
    if (left.count() <= 0) {
      std::string missing, refusals;
      for (const auto& p : settings_.participants) {
        if (accepted.count(p.role)) continue;
        missing += (missing.empty() ? "" : ", ") + p.role;
        if (auto r = refused_.find(p.role); r != refused_.end()) refusals += "; its last HELLO: " + r->second;
        else if (welcomed_.count(p.role)) refusals += "; " + p.role + " was welcomed but sent no CONFIG";
      }
      throw RunFault(missing, 0,
                     "did not complete the handshake within " + seconds_text(settings_.connect_timeout) + refusals,
                     "start it with --connect <the coupler's endpoint>, check the endpoint and the network, or "
                     "raise coupling.connect_timeout");
    }
    auto event = endpoint_.poll(std::min(left, std::chrono::milliseconds(200)));
    if (!event) continue;
    // A connection becomes a participant by a HELLO the coupler accepts; until then nothing it
    // does concerns the run (docs/protocol.md 4.1.1).
    if (!from_participant(*event)) {
      auto* received = std::get_if<transport::Received>(&*event);
      if (received && received->message.type() == MessageType::hello) {
        admit(*received, waiting);
      } else {
        // A planned role's refused first message (e.g. a HELLO of another major) is quoted if
        // the handshake times out.
        if (auto* r = std::get_if<transport::Rejected>(&*event); r && waiting.count(r->from))
          refused_[r->from] = protocol::report(r->error, transport::coupler_role, r->from).reason;
        stranger(*event, "during the handshake");
      }
      continue;
    }
    if (auto* lost = std::get_if<transport::PeerLost>(&*event))
      throw RunFault(lost->peer, 0, lost->describe(), "see the log of " + lost->peer);
    if (auto* rejected = std::get_if<transport::Rejected>(&*event)) {
      send(rejected->from, protocol::make_error(rejected->error, transport::coupler_role, rejected->from));
      throw RunFault(rejected->from, 0, std::string("sent a message the coupler refused: ") + rejected->error.what(),
                     rejected->error.fix());
    }
    auto& received = std::get<transport::Received>(*event);
    const protocol::Message& m = received.message;
    if (m.type() == MessageType::config && !accepted.count(received.from)) {
      accepted[received.from] = protocol::read_config(m);
      entry_.config(received.from, accepted[received.from]);
      refuse_oversized_nodes(received.from, accepted[received.from].node_count);
      node_counts_[received.from] = accepted[received.from].node_count;
      std::cout << "coupler: " << transport::printable_id(accepted[received.from].summary) << "\n";
    } else if (m.type() == MessageType::abort || m.type() == MessageType::error) {
      // The origin is the sender (docs/protocol.md 6), whatever the message names.
      const std::string reason = text_or(m, "reason", "(its " + std::string(protocol::name(m.type())) + " gives no reason)");
      throw RunFault(received.from, 0, "refused its configuration: " + reason, "fix the scene and run plexus check");
    } else {
      throw RunFault(received.from, 0, "sent " + std::string(protocol::name(m.type())) + " during the handshake" +
                                           (m.type() == MessageType::config ? " a second time" : ""),
                     "a participant starts with HELLO and answers WELCOME with CONFIG (docs/protocol.md 4.1)");
    }
  }
  // Early-message limits (docs/protocol.md 3.5): a participant never has more than its data of
  // two steps ahead of the coupler: a membrane its POSITIONS_FORCES (48 bytes a node), the fluid
  // one VELOCITIES per membrane (24 bytes a node), each with a control message or two.
  std::size_t membrane_nodes = 0;
  for (const auto& m : membranes_) membrane_nodes += static_cast<std::size_t>(std::max<std::int64_t>(0, node_counts_[m]));
  for (const auto& p : settings_.participants) {
    const bool is_fluid = p.role == "fluid";
    const std::size_t nodes =
        is_fluid ? membrane_nodes : static_cast<std::size_t>(std::max<std::int64_t>(0, node_counts_[p.role]));
    const std::size_t messages_per_step = is_fluid ? membranes_.size() + 1 : 2;
    early_limit_[p.role] = {2 * messages_per_step + 2,
                            2 * nodes * (is_fluid ? 24 : 48) + (2 * messages_per_step + 2) * control_bytes};
  }
  // The fluid's dt times the exchange interval is the coupling step. A membrane-only scene is quasi-static: a step is one
  // load, and its "time" counts loads (dt = 1).
  dt_ = fluid_ ? accepted.at("fluid").dt_max * static_cast<double>(exchange_interval_) : 1.0;
  if (!(dt_ > 0))
    throw RunFault("fluid", 0, "reported the time step dt = " + std::to_string(dt_),
                   "the fluid must report its dt in CONFIG (dt_max)");
  if (restart_dir && dt_ != checkpoint_dt)
    throw RunFault("coupler", first_step_,
                   "the checkpoint was taken with dt = " + std::to_string(checkpoint_dt) + " s, the scene now gives " +
                       std::to_string(dt_) + " s",
                   "restart with the scene the run was started with (run/scene.toml)");
}

void StepLoop::step(std::uint64_t n, double t) {
  current_step_ = n;
  if (!fluid_) {  // membrane-only: each membrane relaxes under the n-th load
    for (const auto& m : membranes_) send(m, protocol::make_step(n, t, dt_));
    for (const auto& m : membranes_) report(m, wait_for(m, MessageType::step_done, n + 1));
    return;
  }
  // 1. membranes: F(X_n) and X_n. A streamed membrane sent them at the end of step n - 1.
  std::vector<protocol::Message> nodes;
  for (const auto& m : membranes_)
    if (!next_nodes_.count(m)) send(m, protocol::make_step(n, t, dt_));
  for (const auto& m : membranes_) {
    if (auto held = next_nodes_.extract(m)) nodes.push_back(std::move(held.mapped()));
    else nodes.push_back(wait_for(m, MessageType::positions_forces, n));
  }
  // 2. fluid: spread, collide and stream, interpolate. A streamed fluid steps on the last
  // POSITIONS_FORCES (then_step) and its last VELOCITIES ends its step.
  const bool fluid_steps_on_nodes = streamed_.count("fluid") && !membranes_.empty();
  for (std::size_t i = 0; i < membranes_.size(); ++i) {
    entry_.node_data(membranes_[i], nodes[i], membranes_[i], t);
    send("fluid", protocol::forward_node_data(nodes[i], membranes_[i],
                                              fluid_steps_on_nodes && i + 1 == membranes_.size()));
  }
  if (!fluid_steps_on_nodes) send("fluid", protocol::make_step(n, t, dt_));
  for (std::size_t i = 0; i < membranes_.size(); ++i) {
    const protocol::Message u = wait_for("fluid", MessageType::velocities, n);
    std::string origin;
    try {
      origin = protocol::read_node_data(u).origin;
    } catch (const protocol::DecodeError& e) {  // ERROR to the sender, then the run ends (docs/protocol.md 6)
      send("fluid", protocol::make_error(e, transport::coupler_role, "fluid"));
      throw RunFault("fluid", n, std::string("sent VELOCITIES the coupler refused: ") + e.what(), e.fix());
    }
    if (origin != membranes_[i])
      throw RunFault("fluid", n, "sent VELOCITIES for '" + origin + "' where those of " + membranes_[i] + " were due",
                     "answer one VELOCITIES per POSITIONS_FORCES, in the order received");
    entry_.node_data("fluid", u, membranes_[i], t);
    // 3. membranes: X_{n+1} = X_n + u dt
    send(membranes_[i], protocol::forward_node_data(u, membranes_[i]));
    if (fluid_steps_on_nodes && i + 1 == membranes_.size()) report("fluid", u);
  }
  if (!fluid_steps_on_nodes) report("fluid", wait_for("fluid", MessageType::step_done, n + 1));
  // A streamed membrane ends its step with POSITIONS_FORCES(n+1): X_{n+1}, F(X_{n+1}).
  for (const auto& m : membranes_) {
    if (!streamed_.count(m)) {
      report(m, wait_for(m, MessageType::step_done, n + 1));
      continue;
    }
    protocol::Message next = wait_for(m, MessageType::positions_forces, n + 1);
    report(m, next);
    next_nodes_.emplace(m, std::move(next));
  }
}

void StepLoop::report(const std::string& role, const protocol::Message& end_of_step) {
  summary_.compute_seconds[role] = end_of_step.map.real("compute_s").value_or(0);
}

void StepLoop::output(std::uint64_t n, double t) {
  for (const auto& p : settings_.participants) send(p.role, protocol::make_output(n, t, settings_.run_directory.string()));
  for (const auto& p : settings_.participants) wait_for(p.role, MessageType::output_done, n);
  summary_.output_steps.push_back(n);
}

void StepLoop::checkpoint(std::uint64_t n, double t) {
  const std::string name = io::checkpoint_directory_name(n);
  const fs::path dir = settings_.run_directory / "checkpoints" / name;
  fs::create_directories(dir);
  for (const auto& p : settings_.participants) send(p.role, protocol::make_checkpoint(n, t, dir.string()));
  io::CheckpointManifest manifest{static_cast<std::int64_t>(n), t, dt_, settings_.scene_sha256,
                                  {{"coupler", "coupler.h5", ""}}};
  for (const auto& p : settings_.participants)
    for (const auto& file : entry_.checkpoint_files(p.role, wait_for(p.role, MessageType::checkpoint_done, n), dir))
      manifest.files.push_back({p.role, file, ""});
  io::CheckpointWriter w(dir / "coupler.h5");
  w.set_attribute("step", static_cast<std::int64_t>(n));
  w.set_attribute("time", t);
  w.set_attribute("dt", dt_);
  w.commit();
  // The checkpoint counts once every part is on disk and the manifest, written last, holds their
  // SHA-256: only then does "latest" point to it.
  io::write_checkpoint_manifest(dir, manifest);
  io::write_file_atomically(settings_.run_directory / "checkpoints" / "latest", name + "\n");
  summary_.checkpoint_steps.push_back(n);
}

void StepLoop::progress(std::uint64_t n, std::uint64_t last, double t, bool final) {
  const auto now = clock_type::now();
  if (!final && now - last_progress_ < settings_.progress_interval) return;
  last_progress_ = now;
  const double wall = std::chrono::duration<double>(now - start_).count();
  const double done = static_cast<double>(n - first_step_), total = static_cast<double>(last - first_step_);
  const double rate = wall > 0 ? done / wall : 0;
  char line[512];
  int k = std::snprintf(line, sizeof line,
                        "%s step %llu/%llu (%.0f %%), t = %.4g s, %.1f steps/s, %s %.0f s; coupler waits %.0f %%, "
                        "transfers %.1f %%",
                        final ? "done:" : "progress:", static_cast<unsigned long long>(n),
                        static_cast<unsigned long long>(last), total > 0 ? 100.0 * done / total : 100.0, t, rate,
                        final ? "wall" : "ETA", final ? wall : (rate > 0 ? (total - done) / rate : 0.0),
                        wall > 0 ? 100.0 * summary_.wait_seconds / wall : 0.0,
                        wall > 0 ? 100.0 * summary_.transfer_seconds / wall : 0.0);
  for (const auto& [role, s] : summary_.compute_seconds)
    k += std::snprintf(line + k, sizeof line - static_cast<std::size_t>(k), ", %s computes %.0f %% (waits %.0f %%)",
                       role.c_str(), wall > 0 ? 100.0 * s / wall : 0.0, wall > 0 ? 100.0 * (1 - s / wall) : 0.0);
  std::cout << "coupler: " << line << std::endl;
}

LoopSummary StepLoop::run() {
  const std::uint64_t last =
      settings_.steps ? static_cast<std::uint64_t>(*settings_.steps)
                      : static_cast<std::uint64_t>(std::llround(*settings_.duration / dt_));
  summary_.first_step = first_step_;
  summary_.dt = dt_;
  start_ = last_progress_ = clock_type::now();
  std::uint64_t n = first_step_;
  auto time_of = [&](std::uint64_t k) { return static_cast<double>(k) * dt_; };
  // [output] times: each at the step nearest to it (a time between two steps is off by at most dt/2).
  std::set<std::uint64_t> listed;
  for (const double t : settings_.output_times) {
    const auto k = static_cast<std::uint64_t>(std::llround(t / dt_));
    if (k > last)
      throw RunFault("coupler", first_step_,
                     "[output] times lists " + std::to_string(t * 1e3) + " ms, after the end of the run (" +
                         std::to_string(time_of(last) * 1e3) + " ms)",
                     "list times between 0 and the run's duration");
    listed.insert(k);
  }
  const bool periodic = settings_.output_every > 0 || settings_.output_interval > 0;
  if (!settings_.restart && (periodic || listed.count(n))) output(n, time_of(n));
  while (n < last) {
    step(n, time_of(n));
    ++n;
    current_step_ = n;
    const double t = time_of(n);
    if (due(n, t, dt_, settings_.output_interval, settings_.output_every) || listed.count(n) ||
        (n == last && periodic && (summary_.output_steps.empty() || summary_.output_steps.back() != n)))
      output(n, t);
    if (n < last && due(n, t, dt_, settings_.checkpoint_interval, settings_.checkpoint_every)) checkpoint(n, t);
    progress(n, last, t, false);
  }
  summary_.last_step = n;
  summary_.time = time_of(n);
  progress(n, last, summary_.time, true);
  for (const auto& p : settings_.participants) send(p.role, protocol::make_bye("end of the run"));
  // Each participant answers BYE before it exits; a lost peer at this point is not a fault.
  std::set<std::string> open;
  for (const auto& p : settings_.participants) open.insert(p.role);
  const auto deadline = clock_type::now() + std::chrono::seconds(5);
  while (!open.empty() && clock_type::now() < deadline) {
    auto event = endpoint_.poll(std::chrono::milliseconds(100));
    if (!event) continue;
    if (!from_participant(*event)) continue;  // a stranger's BYE or disconnect ends nothing
    if (auto* r = std::get_if<transport::Received>(&*event)) {
      if (r->message.type() == MessageType::bye) open.erase(r->from);
    } else if (auto* lost = std::get_if<transport::PeerLost>(&*event)) {
      open.erase(lost->peer);
    }
  }
  summary_.wall_seconds = std::chrono::duration<double>(clock_type::now() - start_).count();
  return summary_;
}

void StepLoop::abort_all(const std::string& origin, const std::string& reason) {
  for (const auto& p : settings_.participants) {
    try {
      send(p.role, protocol::make_abort({origin, reason}));
    } catch (const std::exception&) {
      // not connected (never joined, or already gone)
    }
  }
  endpoint_.wait_released(std::chrono::milliseconds(1000));
}

}  // namespace plexus::coupler

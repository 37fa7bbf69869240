#include "plexus/participant/participant.hpp"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <set>

#include "plexus/common/config.hpp"
#include "plexus/io/names.hpp"

namespace plexus::participant {
namespace {

transport::DealerOptions dealer_options(const Options& o) {
  transport::DealerOptions d;
  d.liveness.heartbeat_interval = o.heartbeat;
  d.liveness.heartbeat_timeout = 3 * o.heartbeat;
  d.liveness.heartbeat_ttl = 3 * o.heartbeat;
  d.curve = o.curve;
  return d;
}

// The fix when the coupler is lost before WELCOME: a CURVE refusal needs other keys.
std::string fix_for_lost_coupler(const transport::PeerLost& lost, bool curve) {
  if (lost.cause.find("authentication") != std::string::npos)
    return "add this participant's public key (--curve-key FILE: FILE.pub) to coupling.allowed_keys of the scene";
  if (curve)
    return "check that plexus-coupler is running and that --server-key is its public key (coupling.server_key + "
           "\".pub\"): a wrong one fails the CURVE handshake";
  return "check that plexus-coupler is running and reachable";
}

// The sections of the scene a role receives in WELCOME (docs/protocol.md 4.1).
const std::set<std::string>& sections_of(const std::string& role) {
  static const std::set<std::string> fluid{"domain", "geometry", "boundaries", "fluid", "output", "time", "contact"};
  static const std::set<std::string> membrane{"membrane", "cells", "loads", "fluid",  "domain",
                                              "output",   "time",  "contact"};
  return role == "fluid" ? fluid : membrane;
}

std::string listed(const std::set<std::string>& names) {
  std::string text;
  for (const auto& n : names) text += (text.empty() ? "[" : ", [") + n + "]";
  return text;
}

}  // namespace

void Participant::refuse_welcome(const protocol::ErrorReport& report, const std::string& fix) {
  endpoint_->send(transport::coupler_role, protocol::make_error(report));
  endpoint_->wait_released(std::chrono::milliseconds(1000));
  throw Refused(report.reason, fix);
}

// docs/protocol.md 4.1 and 5: a WELCOME carries a session (not 0), only the sections of this role,
// and attachments named by relative paths inside the scene's folder.
void Participant::check_welcome(const protocol::Message& msg) {
  auto report = [&](const char* fault, std::string expected, std::string got, std::string reason) {
    return protocol::ErrorReport{role_, transport::coupler_role, fault, "WELCOME", std::move(expected), std::move(got),
                                 role_ + " refused WELCOME from coupler (" + fault + "): " + std::move(reason)};
  };
  if (msg.header.session == 0)
    refuse_welcome(report("wrong_session", "a session other than 0", "session 0",
                          "session 0 is the session of a HELLO; a WELCOME assigns a non-zero one"),
                   "the coupler must send a random non-zero session id in WELCOME (docs/protocol.md 5)");
  ConfigDocument doc;
  try {
    doc = load_config_string(welcome_.config, "WELCOME config");
  } catch (const Error& e) {  // not TOML: refused here, since no solver can read it
    refuse_welcome(report("bad_config", "a TOML config", "text that is not TOML", e.what()),
                   "the coupler sends the role's sections of the scene as TOML text (docs/protocol.md 4.1)");
  }
  const auto& known = sections_of(role_);
  for (const auto& [key, value] : doc.root) {
    const std::string k(key.str());
    if (!known.count(k))
      refuse_welcome(report("bad_config", "the sections " + listed(known), "a section [" + k.substr(0, 100) + "]",
                            "the config holds the section [" + k.substr(0, 100) + "], which " + role_ +
                                " does not read (its sections are " + listed(known) + ")"),
                     "check the spelling of the section in the scene; a coupler sends a role only its sections");
  }
  const bool can_hold = std::find(options_.capabilities.begin(), options_.capabilities.end(),
                                  protocol::exchange_interval) != options_.capabilities.end();
  const std::int64_t k = welcome_.exchange_interval;
  if (k != 1 && (!can_hold || k < 1 || k > protocol::max_exchange_interval))
    refuse_welcome(report("bad_value",
                          can_hold ? "exchange_interval from 1 to " + std::to_string(protocol::max_exchange_interval)
                                   : "no exchange_interval (this participant did not list the capability)",
                          "exchange_interval = " + std::to_string(k),
                          "the coupler asked for " + std::to_string(k) + " steps per exchange"),
                   "a coupler grants exchange_interval only to a fluid that lists it in HELLO (docs/protocol.md 4.2.2)");
  for (const auto& f : msg.fields) {
    if (f.descriptor().dtype != protocol::DType::u8) continue;
    const std::string why = io::why_not_plain(f.name(), true);
    if (!why.empty())
      refuse_welcome(report("bad_value", "attachments named by relative paths inside the scene's folder",
                            "the attachment name '" + f.name().substr(0, 200) + "'",
                            "the attachment name '" + f.name().substr(0, 200) + "' " + why),
                     "name each attachment by its path relative to the scene file, without '..' (e.g. "
                     "geometry/plexus.png)");
  }
}

Participant::Participant(const std::string& endpoint, const std::string& role, Options options)
    : role_(role), options_(std::move(options)) {
  endpoint_ = std::make_unique<transport::ZmqDealer>(context_, endpoint, role, dealer_options(options_));
  endpoint_->send(transport::coupler_role,
                  protocol::make_hello({role, "plexus " PLEXUS_VERSION, options_.capabilities}));
  const auto deadline = std::chrono::steady_clock::now() + options_.connect_timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      throw Error(role + ": no WELCOME from the coupler at " + endpoint + " within " +
                      std::to_string(options_.connect_timeout.count() / 1000.0) + " s",
                  "start plexus-coupler first, or check the endpoint (and the CURVE keys, if any)");
    auto event = endpoint_->poll(std::min(left, std::chrono::milliseconds(200)));
    if (!event) continue;
    if (auto* lost = std::get_if<transport::PeerLost>(&*event))
      throw Error(role + ": " + lost->describe(), fix_for_lost_coupler(*lost, options_.curve.has_value()));
    if (auto* rejected = std::get_if<transport::Rejected>(&*event))
      throw Error(role + ": the coupler's first message was refused: " + std::string(rejected->error.what()),
                  "the coupler and this participant speak different protocols; use matching plexus versions");
    const auto& msg = std::get<transport::Received>(*event).message;
    if (msg.type() == protocol::MessageType::error) {
      const auto e = protocol::read_error(msg);
      throw Error(role + ": the coupler refused the HELLO: " + e.reason, "use matching plexus versions");
    }
    if (msg.type() == protocol::MessageType::abort) {
      const auto a = protocol::read_abort(msg);
      throw Aborted(role + ": run aborted by " + a.origin + ": " + a.reason, "see the log of " + a.origin);
    }
    protocol::expect(msg, protocol::MessageType::welcome);
    welcome_ = protocol::read_welcome(msg);
    if (auto r = msg.map.text("restart")) restart_ = *r;
    run_directory_ = msg.map.text("run_directory").value_or(".");
    check_welcome(msg);
    started_ = std::chrono::steady_clock::now();
    scene_dir_ = std::filesystem::temp_directory_path() /
                 ("plexus-" + std::to_string(::getpid()) + "-" + std::to_string(welcome_.session));
    for (const auto& f : msg.fields) {
      if (f.descriptor().dtype != protocol::DType::u8) continue;
      const auto path = io::inside(scene_dir_, f.name(), true, "the coupler", "attachment");
      std::filesystem::create_directories(path.parent_path());
      std::ofstream out(path, std::ios::binary);
      out.write(reinterpret_cast<const char*>(f.bytes().data()), static_cast<std::streamsize>(f.bytes().size()));
      if (!out) throw Error(role + ": cannot write the attachment " + path.string(), "check the space in /tmp");
    }
    return;
  }
}

Participant::~Participant() {
  std::error_code ignored;
  if (!scene_dir_.empty()) std::filesystem::remove_all(scene_dir_, ignored);
}

void Participant::finish() {
  send(protocol::make_bye("done"));
  endpoint_->wait_released(std::chrono::milliseconds(1000));
}

// compute_s counts from here (docs/protocol.md 4.2): the coupler's wall clock starts after every
// CONFIG, so the setup before it (geometry, a restore from a checkpoint, a spin-up read) must not
// count, or a restarted run's progress shows more than 100 % computing.
void Participant::accept(const protocol::ConfigAccepted& config) {
  send(protocol::make_config(config));
  started_ = std::chrono::steady_clock::now();
  waiting_seconds_ = 0;
}

void Participant::send(const protocol::Message& message) {
  using protocol::MessageType;
  const MessageType t = message.type();
  if (t != MessageType::step_done && t != MessageType::positions_forces && t != MessageType::velocities)
    return endpoint_->send(transport::coupler_role, message);
  // For the coupler's progress lines (a key readers may ignore, docs/protocol.md section 3.3).
  protocol::Message done = message;
  const double alive = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  done.map.set_real("compute_s", alive - waiting_seconds_);
  endpoint_->send(transport::coupler_role, done);
}

void Participant::wait_released() {
  if (!endpoint_->wait_released(std::chrono::milliseconds(10000)))
    throw Error(role_ + ": the transport did not release the arrays sent 10 s ago",
                "the coupler stopped reading; see its log");
}

void Participant::abort(const std::string& reason) {
  send(protocol::make_abort({role_, reason}));
  endpoint_->wait_released(std::chrono::milliseconds(1000));
}

protocol::Message Participant::next() {
  const auto waiting_since = std::chrono::steady_clock::now();
  struct Account {
    std::chrono::steady_clock::time_point since;
    double& total;
    ~Account() { total += std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count(); }
  } account{waiting_since, waiting_seconds_};
  for (;;) {
    auto event = endpoint_->poll(std::chrono::milliseconds(500));
    if (!event) continue;  // liveness is the heartbeat's job: a lost coupler arrives as PeerLost
    if (auto* lost = std::get_if<transport::PeerLost>(&*event))
      throw Error(role_ + ": " + lost->describe(), "see the coupler's log; the run stops");
    if (auto* rejected = std::get_if<transport::Rejected>(&*event)) {
      std::cerr << role_ << ": refused a message from " << rejected->from << ": " << rejected->error.what() << "\n";
      send(protocol::make_error(rejected->error, role_, rejected->from));
      continue;
    }
    auto& msg = std::get<transport::Received>(*event).message;
    if (msg.type() == protocol::MessageType::abort) {
      const auto a = protocol::read_abort(msg);
      throw Aborted(role_ + ": run aborted by " + a.origin + ": " + a.reason, "see the log of " + a.origin);
    }
    // The coupler refused a message of ours and ends the run with ABORT (docs/protocol.md 6): an
    // ERROR is logged, never answered (two refusing each other's ERRORs would loop).
    if (msg.type() == protocol::MessageType::error) {
      std::cerr << role_ << ": the coupler refused a message: "
                << transport::printable_id(msg.map.text("reason").value_or("(its ERROR gives no reason)"), 400) << "\n";
      continue;
    }
    return std::move(msg);
  }
}

void Participant::refuse(const protocol::DecodeError& error) {
  std::cerr << role_ << ": refused a message from the coupler: " << error.what() << "\n";
  send(protocol::make_error(error, role_, transport::coupler_role));
}

void Participant::refuse(const protocol::ErrorReport& report) {
  std::cerr << role_ << ": " << report.reason << "\n";
  send(protocol::make_error(report));
}

void Participant::refuse(const protocol::Message& message, const std::string& expected) {
  const std::string type(protocol::name(message.type()));
  send(protocol::make_error(protocol::DecodeError(protocol::DecodeFault::unexpected_type, type, expected, type), role_,
                            transport::coupler_role));
}

int run_main(const std::string& role, const std::string& endpoint, const Options& options,
             const std::function<void(Participant&)>& serve) {
  transport::keep_message_buffers_mapped();
  try {
    Participant link(endpoint, role, options);
    try {
      serve(link);
    } catch (const Aborted&) {
      throw;
    } catch (const Refused&) {
      throw;  // the ERROR went out; the coupler ends the run
    } catch (const Error& e) {
      link.abort(e.message());  // a bad scene or a failed write: the coupler names us as the origin
      throw;
    }
    return 0;
  } catch (const Error& e) {
    std::cerr << role << ": error: " << e.message() << "\n";
  } catch (const std::exception& e) {
    std::cerr << role << ": error: " << e.what() << "\n";
  }
  return 1;
}

}  // namespace plexus::participant

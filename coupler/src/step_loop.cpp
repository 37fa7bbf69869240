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

// True when an event at step n (time t) is due for an interval in seconds or in steps.
bool due(std::uint64_t n, double t, double dt, double interval, std::int64_t every) {
  if (every > 0) return n % static_cast<std::uint64_t>(every) == 0;
  if (interval > 0) return std::floor((t + 0.5 * dt) / interval) > std::floor((t - 0.5 * dt) / interval);
  return false;
}

}  // namespace

StepLoop::StepLoop(transport::Endpoint& endpoint, LoopSettings settings)
    : endpoint_(endpoint), settings_(std::move(settings)), entry_(endpoint) {
  for (const auto& p : settings_.participants) {
    if (p.role == "fluid") fluid_ = true;
    else membranes_.push_back(p.role);
  }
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
    if (auto* lost = std::get_if<transport::PeerLost>(&*event))
      throw RunFault(lost->peer, current_step_, lost->describe(), "see the log of " + lost->peer);
    if (auto* rejected = std::get_if<transport::Rejected>(&*event)) {
      send(rejected->from, protocol::make_error(rejected->error, transport::coupler_role, rejected->from));
      throw RunFault(rejected->from, current_step_, std::string("sent a message the coupler refused: ") +
                                                        rejected->error.what(), rejected->error.fix());
    }
    auto& received = std::get<transport::Received>(*event);
    protocol::Message& m = received.message;
    if (m.type() == MessageType::error) {
      const auto e = protocol::read_error(m);
      throw RunFault(received.from, current_step_, "refused a message: " + e.reason,
                     "see the log of " + received.from);
    }
    if (m.type() == MessageType::abort) {
      const auto a = protocol::read_abort(m);
      throw RunFault(a.origin.empty() ? received.from : a.origin, current_step_, "aborted the run: " + a.reason,
                     "see the log of " + received.from);
    }
    if (m.type() == MessageType::bye)
      throw RunFault(received.from, current_step_, "said BYE before the end of the run", "see its log");
    if (m.type() == MessageType::hello)
      throw RunFault(received.from, current_step_, "sent HELLO again (restarted?) during the run",
                     "a participant cannot rejoin a running session; restart the run from a checkpoint");
    if (received.from != from) {
      early_[received.from].push_back(std::move(m));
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
  std::map<std::string, protocol::ConfigAccepted> accepted;
  const auto deadline = clock_type::now() + settings_.connect_timeout;
  while (accepted.size() < settings_.participants.size()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock_type::now());
    if (left.count() <= 0) {
      std::string missing;
      for (const auto& p : settings_.participants)
        if (!accepted.count(p.role)) missing += (missing.empty() ? "" : ", ") + p.role;
      throw RunFault(missing, 0, "did not complete the handshake within " + seconds_text(settings_.connect_timeout),
                     "start it with --connect <the coupler's endpoint>, check the endpoint and the network, or "
                     "raise coupling.connect_timeout");
    }
    auto event = endpoint_.poll(std::min(left, std::chrono::milliseconds(200)));
    if (!event) continue;
    if (auto* lost = std::get_if<transport::PeerLost>(&*event)) {
      if (lost->cause.find("authentication") != std::string::npos) {
        std::cerr << "coupler: refused a connection: " << lost->describe() << "\n";
        continue;  // an unknown CURVE key: the planned participant may still come
      }
      throw RunFault(lost->peer, 0, lost->describe(), "see the log of " + lost->peer);
    }
    if (auto* rejected = std::get_if<transport::Rejected>(&*event)) {
      send(rejected->from, protocol::make_error(rejected->error, transport::coupler_role, rejected->from));
      throw RunFault(rejected->from, 0, std::string("its HELLO was refused: ") + rejected->error.what(),
                     rejected->error.fix());
    }
    auto& received = std::get<transport::Received>(*event);
    const protocol::Message& m = received.message;
    if (m.type() == MessageType::hello) {
      const protocol::Hello hello = protocol::read_hello(m);
      auto it = waiting.find(received.from);
      if (it == waiting.end() || hello.role != received.from) {
        std::string roles;
        for (const auto& p : settings_.participants) roles += (roles.empty() ? "" : ", ") + p.role;
        send(received.from,
             protocol::make_error({"coupler", received.from, "unexpected_type", "HELLO", "one of the roles " + roles,
                                   "role " + hello.role, "this scene has no participant '" + hello.role + "'"}));
        std::cerr << "coupler: refused a HELLO from '" << received.from << "' (the scene needs " << roles << ")\n";
        continue;
      }
      const bool streamed = std::ranges::find(hello.capabilities, protocol::streamed_steps) != hello.capabilities.end();
      if (streamed) streamed_.insert(received.from);
      protocol::Message welcome = protocol::make_welcome(
          {settings_.session, it->second->config, "SI", streamed}, it->second->attachments);
      if (restart_dir) welcome.map.set_text("restart", *restart_dir);
      welcome.map.set_text("run_directory", settings_.run_directory.string());
      send(received.from, welcome);
      std::cout << "coupler: " << hello.role << " joined (" << hello.software_version << ")\n";
      waiting.erase(it);
    } else if (m.type() == MessageType::config) {
      accepted[received.from] = protocol::read_config(m);
      entry_.config(received.from, accepted[received.from]);
      std::cout << "coupler: " << accepted[received.from].summary << "\n";
    } else if (m.type() == MessageType::abort || m.type() == MessageType::error) {
      const std::string reason =
          m.type() == MessageType::abort ? protocol::read_abort(m).reason : protocol::read_error(m).reason;
      throw RunFault(received.from, 0, "refused its configuration: " + reason, "fix the scene and run plexus check");
    } else {
      throw RunFault(received.from, 0, "sent " + std::string(protocol::name(m.type())) + " during the handshake",
                     "a participant starts with HELLO and answers WELCOME with CONFIG (docs/protocol.md 4.1)");
    }
  }
  // The fluid's dt is the coupling step. A membrane-only scene is quasi-static: a step is one
  // load, and its "time" counts loads (dt = 1).
  dt_ = fluid_ ? accepted.at("fluid").dt_max : 1.0;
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
    const auto origin = protocol::read_node_data(u).origin;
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

// The coupler's time loop (docs/protocol.md section 4; DESIGN.md "Processes and the step"):
// handshake with every participant the scene needs, then for each step n -> n+1
//   1. STEP to each membrane; collect POSITIONS_FORCES(n) (X_n, F_n)
//   2. forward them to the fluid (origin = the membrane), then STEP to the fluid; collect one
//      VELOCITIES(n) per membrane and STEP_DONE(n+1)
//   3. forward each VELOCITIES to its membrane; collect STEP_DONE(n+1)
// with OUTPUT and CHECKPOINT between steps when due. With a participant that announced
// streamed steps (protocol 1.1, section 4.2.1) the loop sends fewer messages: a membrane answers
// VELOCITIES(n) with POSITIONS_FORCES(n+1), so it gets STEP only for the loop's first step; the
// fluid steps on the last forwarded POSITIONS_FORCES (then_step) and sends no STEP_DONE.
// Transport-agnostic: the programs pass a ZeroMQ router, the tests the in-process fake.
#pragma once
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/coupler/validate.hpp"
#include "plexus/protocol/messages.hpp"
#include "plexus/transport/endpoint.hpp"

namespace plexus::coupler {

// A fault that ends the run: which process is at fault and at which step.
class RunFault : public Error {
 public:
  RunFault(std::string origin, std::uint64_t step, const std::string& cause, std::string fix)
      : Error(origin + " at step " + std::to_string(step) + ": " + cause, std::move(fix)),
        origin_(std::move(origin)), step_(step) {}
  const std::string& origin() const { return origin_; }
  std::uint64_t step() const { return step_; }

 private:
  std::string origin_;
  std::uint64_t step_;
};

struct ParticipantPlan {
  std::string role;                      // "fluid", "membrane/0"
  std::string config;                    // its part of the scene (TOML)
  std::vector<protocol::Field> attachments;
};

struct LoopSettings {
  std::uint64_t session = 0;                  // the session id the transport stamps
  std::vector<ParticipantPlan> participants;
  std::optional<double> duration;             // s; or
  std::optional<std::int64_t> steps;
  double output_interval = 0;                 // s (0: by steps or none)
  std::int64_t output_every = 0;
  std::vector<double> output_times;           // s: outputs also at the steps nearest to these
  double checkpoint_interval = 0;
  std::int64_t checkpoint_every = 0;
  std::filesystem::path run_directory;
  std::chrono::milliseconds connect_timeout{30000}, step_timeout{60000};
  std::chrono::milliseconds progress_interval{2000};
  bool restart = false;                       // resume from run_directory/checkpoints/latest
  std::string scene_sha256;                   // of the scene file, in each checkpoint's manifest
};

// What the loop did, for the run log and the tests.
struct LoopSummary {
  std::uint64_t first_step = 0, last_step = 0;
  double dt = 0, time = 0;
  double wall_seconds = 0, wait_seconds = 0;  // total, and spent waiting for participants
  double transfer_seconds = 0;                 // spent handing messages to the transport
  std::map<std::string, double> compute_seconds;  // reported by each participant
  std::vector<std::uint64_t> output_steps, checkpoint_steps;
};

class StepLoop {
 public:
  StepLoop(transport::Endpoint& endpoint, LoopSettings settings);
  // HELLO/WELCOME/CONFIG with every planned participant; throws RunFault.
  void handshake();
  // Runs to the end and says BYE; throws RunFault (after which the caller aborts everyone).
  LoopSummary run();
  // ABORT to every participant that is still connected (best effort, never throws).
  void abort_all(const std::string& origin, const std::string& reason);

 private:
  protocol::Message wait_for(const std::string& from, protocol::MessageType type, std::uint64_t step);
  void send(const std::string& to, const protocol::Message& m);
  void output(std::uint64_t n, double t);
  void checkpoint(std::uint64_t n, double t);
  void step(std::uint64_t n, double t);
  // Records compute_s of the message that ended the participant's step.
  void report(const std::string& role, const protocol::Message& end_of_step);
  void progress(std::uint64_t n, std::uint64_t last, double t, bool final);

  transport::Endpoint& endpoint_;
  LoopSettings settings_;
  std::vector<std::string> membranes_;
  bool fluid_ = false;
  double dt_ = 0;
  std::uint64_t first_step_ = 0, current_step_ = 0;
  std::map<std::string, std::vector<protocol::Message>> early_;  // arrived before they were waited for
  std::set<std::string> streamed_;                     // roles driven with streamed steps
  std::map<std::string, protocol::Message> next_nodes_;  // POSITIONS_FORCES(n+1) of streamed membranes
  LoopSummary summary_;
  std::chrono::steady_clock::time_point start_, last_progress_;
  EntryChecks entry_;  // numbers and names that enter here (validate.hpp)
};

}  // namespace plexus::coupler

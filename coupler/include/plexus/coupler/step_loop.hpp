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
//
// Strangers (docs/protocol.md 4.1.1): only a connection that was sent WELCOME is a participant,
// and only on that connection (routing id and transport connection). Whatever else arrives - a
// garbage frame, a HELLO of a role the scene lacks or has already welcomed, CONFIG before
// WELCOME, ERROR, ABORT, BYE, a disconnect - is answered with a rate-limited ERROR or dropped,
// logged with the sender's printable routing id and address, never queued, and never ends the
// run. The origin of a participant's ERROR or ABORT is its role, never a field of the message.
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
  std::size_t max_frame_bytes = std::size_t{1} << 30;  // the transport's frame limit, for messages (3.5)
  std::string scene_sha256;                   // of the scene file, in each checkpoint's manifest
  // Fluid steps per coupling step (docs/protocol.md 4.2.2): granted to a fluid that lists the
  // capability exchange_interval; a fluid that does not is exchanged with every step.
  std::int64_t exchange_interval = 1;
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

// How many messages, and how many bytes, a participant may have waiting ahead of the step the
// coupler is in (docs/protocol.md 3.5): derived from the node counts announced in CONFIG.
struct QueueLimit {
  std::size_t messages = 0, bytes = 0;
};

class StepLoop {
 public:
  // Throws plexus::Error for session 0: participants would take it for "no session yet".
  StepLoop(transport::Endpoint& endpoint, LoopSettings settings);
  // HELLO/WELCOME/CONFIG with every planned participant; throws RunFault.
  void handshake();
  // Runs to the end and says BYE; throws RunFault (after which the caller aborts everyone).
  LoopSummary run();
  // ABORT to every participant that is still connected (best effort, never throws).
  void abort_all(const std::string& origin, const std::string& reason);
  // The early-message limit of each role, known after the handshake.
  const std::map<std::string, QueueLimit>& queue_limits() const { return early_limit_; }

 private:
  // The sender of an event; a participant only on the connection it was welcomed on.
  bool from_participant(const transport::Event& event) const;
  // A stranger's event: answered (rate-limited) or dropped, and logged; never throws.
  void stranger(const transport::Event& event, const std::string& during);
  // A HELLO from a connection that is not a participant yet: WELCOME or a refusal.
  void admit(const transport::Received& hello, std::map<std::string, const ParticipantPlan*>& waiting);
  // The rate limit of ERROR replies and log lines about strangers: true if this one may go.
  bool may_tell_stranger(const std::string& from);
  void reply_to_stranger(const std::string& from, const std::string& address, const protocol::ErrorReport& r,
                         const std::string& what);
  void refuse_oversized_nodes(const std::string& role, std::int64_t node_count);
  void queue_early(const std::string& from, protocol::Message m);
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
  std::map<std::string, std::size_t> early_bytes_;
  std::map<std::string, QueueLimit> early_limit_;
  std::map<std::string, std::int64_t> node_counts_;  // announced in CONFIG
  std::map<std::string, transport::Connection> welcomed_;  // role -> the connection it was welcomed on
  std::map<std::string, std::string> refused_;              // planned role -> why its last HELLO was refused
  struct StrangerBudget {
    std::chrono::steady_clock::time_point window{};
    int told = 0;
    std::size_t dropped = 0;
  };
  std::map<std::string, StrangerBudget> strangers_;  // per routing id, at most 256 kept
  StrangerBudget all_strangers_;
  std::optional<std::string> restart_dir_;             // the checkpoint directory sent in WELCOME
  std::set<std::string> streamed_;                     // roles driven with streamed steps
  std::int64_t exchange_interval_ = 1;                 // granted to the fluid in WELCOME
  std::map<std::string, protocol::Message> next_nodes_;  // POSITIONS_FORCES(n+1) of streamed membranes
  LoopSummary summary_;
  std::chrono::steady_clock::time_point start_, last_progress_;
  EntryChecks entry_;  // numbers and names that enter here (validate.hpp)
};

}  // namespace plexus::coupler

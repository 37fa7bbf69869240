// The participant side of the protocol, shared by plexus-fluid and plexus-membrane (and a
// template for any other solver): connect, HELLO, wait for WELCOME, then receive the coupler's
// requests one by one. Faults become exceptions that the program turns into a non-zero exit
// naming the cause: the coupler lost, an ABORT from the coupler, or no WELCOME in time.
#pragma once
#include <chrono>
#include <functional>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/protocol/messages.hpp"
#include "plexus/transport/zmq_endpoint.hpp"

namespace plexus::participant {

struct Options {
  std::chrono::milliseconds connect_timeout{30000};  // HELLO sent -> WELCOME received
  std::chrono::milliseconds heartbeat{1000};         // ZeroMQ heartbeat interval; a peer silent
                                                     // for 3 intervals is lost
  std::optional<transport::CurveClient> curve;
  std::vector<std::string> capabilities{"checkpoint", "output"};  // add protocol::streamed_steps
                                                                 // when the solver implements 4.2.1
};

// The run ended by an ABORT from the coupler (origin and reason in the message).
class Aborted : public Error {
 public:
  using Error::Error;
};

// A message this participant refused with ERROR (docs/protocol.md 6): the coupler ends the run,
// so no ABORT follows; the program exits non-zero.
class Refused : public Error {
 public:
  using Error::Error;
};

class Participant {
 public:
  // Connects to the coupler, says HELLO and waits for WELCOME. Attachments of the WELCOME
  // (geometry images, meshes) are written under scene_dir() with their relative names.
  Participant(const std::string& endpoint, const std::string& role, Options options = {});
  ~Participant();

  const std::string& role() const { return role_; }
  const std::string& config() const { return welcome_.config; }  // the participant's TOML
  const std::filesystem::path& scene_dir() const { return scene_dir_; }
  // The checkpoint directory to restore from, when the coupler restarts a run.
  const std::optional<std::string>& restart_directory() const { return restart_; }
  // The coupler's run directory (WELCOME key run_directory; "." from a coupler that does not
  // send it): where a participant writes what it leaves behind on a fault.
  const std::string& run_directory() const { return run_directory_; }
  // The coupler confirmed streamed steps (WELCOME key streamed_steps; only when HELLO listed the
  // capability protocol::streamed_steps in Options::capabilities): docs/protocol.md 4.2.1.
  bool streamed_steps() const { return welcome_.streamed_steps; }
  // Fluid steps per coupling step granted by the coupler (WELCOME key exchange_interval; 1 unless
  // HELLO listed protocol::exchange_interval): docs/protocol.md 4.2.2.
  std::int64_t exchange_interval() const { return welcome_.exchange_interval; }

  // CONFIG: the config was accepted (derived parameters for the coupler).
  void accept(const protocol::ConfigAccepted& config);
  // The next request of the coupler. ERROR replies to refused messages are sent here;
  // throws Aborted on ABORT, plexus::Error when the coupler is lost.
  protocol::Message next();
  // STEP_DONE, POSITIONS_FORCES and VELOCITIES (the messages that end a step) get the key
  // compute_s: the seconds this process has computed so far, not waited for the coupler.
  void send(const protocol::Message& message);
  // ERROR for a valid message that has no place here ("expected" lists what would have).
  void refuse(const protocol::Message& message, const std::string& expected);
  // ERROR for a message that cannot be read (a malformed POSITIONS_FORCES or VELOCITIES) or
  // whose numbers are refused (coupler/validate.hpp); the participant then waits for the ABORT.
  void refuse(const protocol::DecodeError& error);
  void refuse(const protocol::ErrorReport& report);
  // Before overwriting arrays sent borrowed: waits until the transport has released them.
  void wait_released();
  // Answers the coupler's BYE (the orderly end).
  void finish();
  // Tells the coupler that this participant stops the run (an instability, a bad config).
  void abort(const std::string& reason);

 private:
  void check_welcome(const protocol::Message& welcome);
  [[noreturn]] void refuse_welcome(const protocol::ErrorReport& report, const std::string& fix);
  std::string role_;
  Options options_;
  zmq::context_t context_;
  std::unique_ptr<transport::ZmqDealer> endpoint_;
  protocol::Welcome welcome_;
  std::optional<std::string> restart_;
  std::string run_directory_;
  std::filesystem::path scene_dir_;
  std::chrono::steady_clock::time_point started_;
  double waiting_seconds_ = 0;  // inside next(), waiting for the coupler
};

// main() of a participant: connects as `role`, runs serve(link) and returns 0; on a fault it sends
// ABORT naming this participant (unless the coupler aborted), prints the error and returns 1.
int run_main(const std::string& role, const std::string& endpoint, const Options& options,
             const std::function<void(Participant&)>& serve);

}  // namespace plexus::participant

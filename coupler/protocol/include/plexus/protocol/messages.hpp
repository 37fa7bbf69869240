// Building and reading each message type (docs/protocol.md §4), so that no caller spells
// map keys or field names by hand.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "plexus/protocol/message.hpp"

namespace plexus::protocol {

// A fresh random non-zero session id for the coupler.
std::uint64_t new_session_id();

// Throws DecodeError(unexpected_type) "expected HELLO, got STEP".
void expect(const Message& message, MessageType expected);

// The capability a participant lists in HELLO when it can take streamed steps (docs/protocol.md
// 4.2.1, protocol 1.1): a membrane answers VELOCITIES(n) with POSITIONS_FORCES(n+1), a fluid steps
// on the POSITIONS_FORCES marked then_step. The coupler confirms it in WELCOME.
inline constexpr std::string_view streamed_steps = "streamed_steps";
// The capability a fluid lists in HELLO when it can hold the spread forces for k of its own steps
// and answer with the velocities averaged over them (docs/protocol.md 4.2.2, protocol 1.2). The
// coupler grants it in WELCOME (exchange_interval = k) and then steps everyone by k fluid steps.
inline constexpr std::string_view exchange_interval = "exchange_interval";
inline constexpr std::int64_t max_exchange_interval = 1000;

// HELLO: the first message of a participant.
struct Hello {
  std::string role;                       // "fluid", "membrane/0"; equals the routing id
  std::string software_version;           // e.g. "plexus 0.1.0"
  std::vector<std::string> capabilities;  // e.g. {"checkpoint", "output"}
};
Message make_hello(const Hello& hello);
Hello read_hello(const Message& message);

// WELCOME: the coupler's answer to an accepted HELLO; header.session is the session.
// Attachments (geometry images, meshes) travel as u8 fields; they are borrowed.
struct Welcome {
  std::uint64_t session = 0;
  std::string config;   // the participant's part of the scene, TOML text
  std::string units = "SI";
  bool streamed_steps = false;  // the coupler drives this participant with streamed steps
  std::int64_t exchange_interval = 1;  // fluid steps per coupling step (key sent only when > 1)
};
Message make_welcome(const Welcome& welcome, std::vector<Field> attachments = {});
Welcome read_welcome(const Message& message);

// CONFIG: the participant accepted its config. Optional derived parameters:
// node_count (membrane), dt_max [s] (the participant's stability limit; 0 = none).
struct ConfigAccepted {
  std::int64_t node_count = 0;
  double dt_max = 0;
  std::string summary;  // one line a person reads in the coupler's log
};
Message make_config(const ConfigAccepted& config);
ConfigAccepted read_config(const Message& message);

// STEP: advance from step n at time t by dt. Also used as the header of the data messages.
Message make_step(std::uint64_t step, double time, double dt);
// STEP_DONE: the participant has reached step n+1 (header.step = n+1).
Message make_step_done(std::uint64_t step, double time);

// POSITIONS_FORCES: node positions X_n [m] and forces F_n [N], 3 components per node,
// borrowed. origin ("membrane/0") is set when the coupler forwards it to the fluid.
Message make_positions_forces(std::uint64_t step, double time, double dt,
                              std::span<const double> positions, std::span<const double> forces,
                              std::string origin = {});
// VELOCITIES: u(X_n) [m/s], 3 components per node, borrowed; origin echoes the
// POSITIONS_FORCES it answers.
Message make_velocities(std::uint64_t step, double time, double dt,
                        std::span<const double> velocities, std::string origin = {});
// The coupler's copy of a received POSITIONS_FORCES or VELOCITIES for the other participant:
// same header and arrays (received arrays are owned, so the copy shares them: nothing is copied
// or borrowed), and the map {origin}. then_step marks the last POSITIONS_FORCES of step n for a
// fluid with streamed steps: it stands in for STEP(n).
Message forward_node_data(const Message& received, std::string origin, bool then_step = false);
// Node data of POSITIONS_FORCES / VELOCITIES, checked: 3 components, equal counts, units.
struct NodeData {
  std::span<const double> positions, forces, velocities;  // the ones the type carries
  std::string origin;
  bool then_step = false;  // POSITIONS_FORCES: the fluid steps after spreading it
};
NodeData read_node_data(const Message& message);

// CHECKPOINT / OUTPUT: write to directory at this step; the *_DONE answers list the files.
Message make_checkpoint(std::uint64_t step, double time, std::string directory);
Message make_checkpoint_done(std::uint64_t step, std::vector<std::string> files);
Message make_output(std::uint64_t step, double time, std::string directory);
Message make_output_done(std::uint64_t step, std::vector<std::string> files);
std::string read_directory(const Message& checkpoint_or_output);
std::vector<std::string> read_files(const Message& checkpoint_done_or_output_done);

// ERROR: names the peer whose message was refused, the message type, what was expected
// and what arrived.
struct ErrorReport {
  std::string origin;        // who refuses ("coupler")
  std::string peer;          // whose message is refused ("membrane/0")
  std::string fault;         // name(DecodeFault), e.g. "major_mismatch"
  std::string message_type;  // "HELLO", or "type 99" for an unknown code
  std::string expected;
  std::string got;
  std::string reason;        // one sentence for a person
};
ErrorReport report(const DecodeError& error, std::string origin, std::string peer);
Message make_error(const ErrorReport& report);
Message make_error(const DecodeError& error, std::string origin, std::string peer);
ErrorReport read_error(const Message& message);

// ABORT: the run ends; every process exits non-zero naming the origin.
struct Abort {
  std::string origin;
  std::string reason;
};
Message make_abort(const Abort& abort);
Abort read_abort(const Message& message);

// BYE: orderly end; reason is free text ("end time reached").
Message make_bye(std::string reason);
std::string read_bye(const Message& message);

}  // namespace plexus::protocol

// The coupler's part of a scene: [scene], [time], [output], [checkpoint], [coupling];
// and the split of the file into what each participant receives in WELCOME.
//
//   [time]        duration = "40 ms"   or   steps = 1000 (exactly one)
//   [output]      interval = "1 ms" (or every = N steps); fluid = ["velocity", "pressure", "solid"];
//                 cells = true (positions, triangles, forces) ; no [output]: nothing written
//                 times = ["0 ms", "8 ms"]: outputs also at these times (each at the nearest step),
//                 and the rows of the run's table (plexus table)
//   [checkpoint]  interval = "10 ms" (or every = N steps)
//   [coupling]    endpoint = "tcp://*:5555" (coupler binds; default ipc://<run dir>/coupler.sock)
//                 connect = "tcp://head-node:5555" (what participants connect to; default = endpoint)
//                 step_timeout = "60 s"; connect_timeout = "30 s"; heartbeat = "1 s"
//                 max_frame = "1 GiB": the longest frame the coupler takes (B, KiB, MiB, GiB; docs/protocol.md
//                 3.5); a peer that sends a longer one is disconnected by ZeroMQ before it is held
//                 exchange_interval = 4 (fluid steps per exchange with the membranes, default 1; "auto": the
//                 largest k at which the membranes' explicit step number stays below 1, chosen by plexus run;
//                 docs/protocol.md 4.2.2)
//                 curve = true; server_key = "keys/coupler.key"; allowed_keys = ["keys/fluid.pub", ...]
//                 fluid_key = "keys/fluid.key", membrane_key = "keys/membrane.key": the secret keys
//                 `plexus run` gives the participants it starts on this machine
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "plexus/common/config.hpp"

namespace plexus::coupler {

struct CouplerScene {
  std::string name, description;
  std::optional<double> duration;       // s
  std::optional<std::int64_t> steps;
  // Output and checkpoints: an interval in seconds or in steps (0 = none).
  double output_interval = 0;
  std::int64_t output_every = 0;
  std::vector<double> output_times;  // s, sorted, in [0, duration]
  std::vector<std::string> fluid_fields;
  bool cell_output = false;
  double checkpoint_interval = 0;
  std::int64_t checkpoint_every = 0;
  // Coupling.
  std::string endpoint;  // empty: ipc in the run directory
  std::string connect;   // empty: same as endpoint
  double step_timeout = 60, connect_timeout = 30, heartbeat = 1;  // s
  std::size_t max_frame_bytes = std::size_t{1} << 30;             // [coupling] max_frame
  std::int64_t exchange_interval = 1;  // fluid steps per coupling step
  bool exchange_interval_auto = false;  // "auto": plexus run chooses (coupler: 1 unless told)
  bool curve = false;
  std::filesystem::path server_key;
  std::vector<std::filesystem::path> allowed_keys;
  std::filesystem::path fluid_key, membrane_key;  // for `plexus run`; empty: not given
  // Which participants the scene needs.
  bool has_fluid = false, has_cells = false;
};

// Reads the coupler's sections and refuses unknown top-level sections.
CouplerScene read_coupler_scene(ConfigNode& root, const std::filesystem::path& scene_dir);

// The default endpoint of a run on one machine: ipc://<run dir>/coupler.sock, or a socket in
// /tmp named after the run when that path exceeds the 107 characters of a Unix socket address.
std::string local_endpoint(const std::filesystem::path& run_directory);

// The text each participant gets in WELCOME: its own sections plus [output] and [time].
std::string participant_config(const toml::table& root, const std::string& role);

// The files a participant reads besides its config ([geometry] image for the fluid, [[cells]]
// mesh for the membrane), as written in the scene: paths relative to the scene file, sent as
// WELCOME attachments so that a participant on another node needs nothing but the endpoint.
// Throws ConfigError for an absolute path or one that leaves the scene's folder.
std::vector<std::string> attached_files(const toml::table& root, const std::string& role);
// Those of every role: the files of the scene besides the scene file (its checkpoint fingerprint,
// io::scene_sha256).
std::vector<std::string> attached_files(const toml::table& root);

// The cells' reference meshes that `plexus run` writes into the run directory, named
// reference_meshes/cell_<i>.ply for each [[cells]] entry i (docs/protocol.md 4.1.2; the name of
// membrane/reference_mesh.hpp): the coupler attaches them to the membrane's WELCOME under these
// names. All of them, or none when none is there (a coupler started by hand); throws plexus::Error
// when only some are.
std::vector<std::string> reference_mesh_files(const toml::table& root, const std::filesystem::path& run_directory);

}  // namespace plexus::coupler

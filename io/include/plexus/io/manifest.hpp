// The manifest of a checkpoint (docs/output.md, "Checkpoints"): the step, time and dt it was taken
// at, the SHA-256 of the scene, and every participant's file with its SHA-256. The coupler writes it
// last, atomically (manifest.txt.tmp + rename), after every CHECKPOINT_DONE and its own coupler.h5,
// and only then points checkpoints/latest at the directory. A restart verifies all of it before any
// process starts (verify_checkpoint), so a damaged or edited checkpoint is refused with its cause
// instead of being run from.
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace plexus::io {

inline constexpr const char* manifest_file_name = "manifest.txt";

struct ManifestEntry {
  std::string role;    // "coupler", "fluid", "membrane/0"
  std::string file;    // a plain file name inside the checkpoint directory ("fluid.h5")
  std::string sha256;  // lower-case hex, as sha256sum prints it
};

struct CheckpointManifest {
  std::int64_t step = 0;
  double time = 0, dt = 0;  // s
  std::string scene_sha256;
  std::vector<ManifestEntry> files;
};

// "step_0000000100": the directory of the checkpoint of step n (docs/protocol.md 4.3).
std::string checkpoint_directory_name(std::uint64_t step);

// Fills in the SHA-256 of every file (each name must be plain, the file in `dir`) and writes
// dir/manifest.txt atomically. Throws plexus::Error naming the file and the role that listed it.
void write_checkpoint_manifest(const std::filesystem::path& dir, CheckpointManifest manifest);

// Parses dir/manifest.txt strictly; throws plexus::Error naming the line that is wrong.
CheckpointManifest read_checkpoint_manifest(const std::filesystem::path& dir);

// What the restarted run knows before it starts.
struct RestartExpectations {
  std::string scene_sha256;             // of the run's scene.toml; empty: not compared
  std::vector<std::string> roles;       // the participants the scene has: each must have a file
  std::optional<std::int64_t> last_step;  // the run's last step, when the scene gives steps
  std::optional<double> end_time;         // s, when the scene gives a duration
};

struct VerifiedCheckpoint {
  std::filesystem::path directory;
  std::int64_t step = 0;
  double time = 0, dt = 0;
};

// The checkpoint run_directory/checkpoints/latest points to, verified: the name in `latest` is a
// plain "step_<n>" directory inside checkpoints/; its manifest parses; step, time and dt are in
// range (0 <= step <= 2^53, dt finite, positive and normal, time = step dt) and agree with the
// directory's name, with coupler.h5 and with the `step` attribute of every participant's HDF5 file;
// every file's SHA-256 matches; the scene's hash matches; every expected role has a file; no float64
// dataset of an HDF5 file holds NaN or infinity. Throws plexus::Error with the first violation.
VerifiedCheckpoint verify_checkpoint(const std::filesystem::path& run_directory, const RestartExpectations& expected);

}  // namespace plexus::io

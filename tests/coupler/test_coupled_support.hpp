// Helpers of the coupled-run tests: shortened copies of configs/capsule_shear.toml, fluid-only box scenes, child
// processes with bounded waits, and reading back what a run wrote (CSV series, HDF5 datasets).
#pragma once
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace plexus::test {

std::filesystem::path program(const std::string& name);  // PLEXUS_BINARY_DIR/bin/<name>

// A copy of configs/capsule_shear.toml in `dir` run for `steps` steps, with output and
// checkpoints every so many steps (0: none) and, if not empty, this [coupling] endpoint.
std::filesystem::path capsule_scene(const std::filesystem::path& dir, std::int64_t steps, std::int64_t output_every,
                                    std::int64_t checkpoint_every, const std::string& endpoint = "");

// The head of a fluid-only scene of plasma (D3Q19, this collision and tau) in a box of `size`
// (a TOML array) at dx = 1 um, periodic in y between walls at the z faces; along x periodic, or
// inlet-outlet at this peak velocity if one is given. It ends inside [fluid]: further [fluid]
// keys and the later sections are the caller's.
std::string box_channel_scene(const std::string& name, const std::string& size, const std::string& collision,
                              const std::string& tau, const std::string& inlet_peak_velocity = "");

// The seed's zebrafish cell and moduli in the probe channel of docs/validation.md ("Mesh spacing and
// wall gap of a stiff membrane"): 40 x 16 x 6 um, walls on y and z, inlet peak 60 um/s, D3Q19 TRT at
// dx = 1 um; the cell's centre at (20 um, center_y_um, 3 um), outputs every `interval`.
struct SeedChannel {
  std::string name = "seed-channel";
  double tau = 2.0;
  std::string update = "implicit";
  int subdivisions = 2;  // 162 nodes
  double center_y_um = 8;
  std::string duration = "0.5 ms", interval = "0.1 ms";
  std::string fluid_output;  // e.g. "[\"velocity\"]"; empty: no fields
};
std::string seed_channel_scene(const SeedChannel& c);

// A child process in its own process group, its output to `log`.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::filesystem::path& log);
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child();  // kills the group if still running

  // The exit status, or -1 if it was still running after `timeout` (then it is killed).
  int wait(std::chrono::milliseconds timeout);
  void signal(int sig) const;
  bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

// Runs argv to completion (killed after `timeout`); the exit status, -1 on timeout.
int run(const std::vector<std::string>& argv, const std::filesystem::path& log,
        std::chrono::milliseconds timeout = std::chrono::seconds(60));

std::string read_text(const std::filesystem::path& path);

// The rows of a CSV series (header skipped), one vector of numbers per row.
std::vector<std::vector<double>> read_csv_rows(const std::filesystem::path& path);

// A float64 dataset of an HDF5 file, flattened; throws if missing.
std::vector<double> read_dataset(const std::filesystem::path& file, const std::string& name);

// A fresh, empty directory under the system temporary directory.
std::filesystem::path fresh_directory(const std::string& name);

// The fluid_<step>.h5 files of a run directory, in step order.
std::vector<std::filesystem::path> fluid_frames(const std::filesystem::path& run);

// A copy of a run directory's regular files (no socket) into `to` (emptied first), leaving out the
// files named in `except` (e.g. the outputs a restart must write again).
void copy_run(const std::filesystem::path& from, const std::filesystem::path& to,
              const std::vector<std::string>& except = {});

}  // namespace plexus::test

// `plexus run --restart` on a tampered checkpoint (issue 12; docs/output.md, "Checkpoints"): the
// launcher verifies the checkpoint before any process starts and refuses it with the cause, and
// an intact copy of the same checkpoint restarts. A short capsule run (20 steps, checkpoint at 10)
// is made once; each case edits a copy of its run directory.
//
// Mutation watched failing: the verification hook in coupler/launcher/main.cpp (run(), `if
// (!restart.empty()) { ... io::verify_checkpoint ... }`) dropped -> every refusal below fails: the
// processes start (coupler.log is rewritten) and the coupler's own verification ends the run later,
// naming the coupler instead of the launcher refusing before anything starts.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "plexus/io/checkpoint.hpp"
#include "plexus/io/files.hpp"
#include "png_writer.hpp"
#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;

namespace {

class RestartTampered : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fresh_directory("restart-tampered");
    const fs::path scene = capsule_scene(dir_, 20, 0, 10);
    ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir_ / "original").string()},
                  dir_ / "original.log"),
              0)
        << read_text(dir_ / "original.log");
  }
  // A copy of the original run, edited by `tamper`, restarted: the exit status; `log` holds the output.
  static int restart(const std::string& name, const std::function<void(const fs::path& checkpoint)>& tamper,
                     std::string& log, std::string& coupler_log_after) {
    const fs::path run_dir = dir_ / name;
    copy_run(dir_ / "original", run_dir);
    const std::string before = read_text(run_dir / "coupler.log");
    tamper(run_dir / "checkpoints" / "step_0000000010");
    const int status = run({program("plexus").string(), "run", "--restart", run_dir.string()}, dir_ / (name + ".log"));
    log = read_text(dir_ / (name + ".log"));
    coupler_log_after = read_text(run_dir / "coupler.log");
    if (coupler_log_after == before) coupler_log_after.clear();  // no process started
    return status;
  }
  static fs::path dir_;
};
fs::path RestartTampered::dir_;

TEST_F(RestartTampered, AnIntactCopyRestarts) {
  std::string log, coupler;
  EXPECT_EQ(restart("intact", [](const fs::path&) {}, log, coupler), 0) << log;
  EXPECT_NE(log.find("restarting from"), std::string::npos) << log;
}

TEST_F(RestartTampered, ScaledPopulationsAreRefusedBeforeAnyProcessStarts) {
  std::string log, coupler;
  const int status = restart("scaled", [](const fs::path& cp) {
    std::vector<double> f;
    std::int64_t steps_done = 0, step = 0;
    {
      const plexus::io::CheckpointReader r(cp / "fluid.h5");
      f = r.read_float64("populations", r.shape("populations"));
      steps_done = r.int64_attribute("steps_done");
      step = r.int64_attribute("step");
    }
    for (double& v : f) v *= 1.5;
    plexus::io::CheckpointWriter w(cp / "fluid.h5");
    w.write("populations", f, {f.size()});
    w.set_attribute("steps_done", steps_done);
    w.set_attribute("step", step);
    w.commit();
  }, log, coupler);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("fluid's file fluid.h5 was changed after it was written"), std::string::npos) << log;
  EXPECT_EQ(coupler, "") << "a process started: " << coupler;
}

TEST_F(RestartTampered, CouplerStepTenToTheTwelveIsRefusedBeforeAnyProcessStarts) {
  std::string log, coupler;
  const int status = restart("step", [](const fs::path& cp) {
    double time = 0, dt = 0;
    {
      const plexus::io::CheckpointReader r(cp / "coupler.h5");
      time = r.float64_attribute("time");
      dt = r.float64_attribute("dt");
    }
    plexus::io::CheckpointWriter w(cp / "coupler.h5");
    w.set_attribute("step", std::int64_t{1'000'000'000'000});
    w.set_attribute("time", time);
    w.set_attribute("dt", dt);
    w.commit();
  }, log, coupler);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("coupler's file coupler.h5 was changed"), std::string::npos) << log;
  EXPECT_EQ(coupler, "") << "a process started: " << coupler;
}

TEST_F(RestartTampered, LatestLeadingOutOfTheRunIsRefused) {
  std::string log, coupler;
  const int status = restart("latest", [](const fs::path& cp) {
    plexus::io::write_file_atomically(cp.parent_path() / "latest", "../../../../../etc\n");
  }, log, coupler);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("holds the checkpoint name '../../../../../etc', which contains '/'"), std::string::npos) << log;
  EXPECT_EQ(coupler, "") << "a process started: " << coupler;
}

// A straight channel 24 x 8 px (0.5 um pixels) in a 24 x 12 px image, fluid light; `notch` darkens
// one more pixel of its wall row (a different geometry).
void write_channel_png(const fs::path& path, bool notch) {
  std::vector<std::uint8_t> gray(24 * 12, 0);
  for (int y = 2; y < 10; ++y)
    for (int x = 0; x < 24; ++x) gray[static_cast<std::size_t>(y * 24 + x)] = 255;
  if (notch) gray[2 * 24 + 12] = 0;
  write_gray_png(path, 24, 12, gray);
}

}  // namespace

// The scene's fingerprint in the manifest covers the files the scene reads (io::scene_sha256): a
// run directory whose geometry image was replaced after the checkpoint is refused before any process
// starts, naming the scene; the untouched copy restarts. Kills: the fingerprint of scene.toml alone
// (io::sha256_file, as before; checked: the notched image restarts).
TEST(RestartTamperedGeometry, AReplacedImageIsAnotherScene) {
  const fs::path dir = fresh_directory("restart-tampered-image");
  fs::create_directories(dir / "geometry");
  write_channel_png(dir / "geometry" / "channel.png", false);
  std::ofstream(dir / "scene.toml") << R"([scene]
name = "tampered-image"
[domain]
dx = "0.5 um"
[geometry]
shape = "mask"
image = "geometry/channel.png"
pixel_size = "0.5 um"
depth = "3 um"
fluid = "light"
[boundaries]
x = "inlet-outlet"
y = "walls"
z = "walls"
peak_velocity = "60 um/s"
[fluid]
lattice = "D3Q19"
collision = "TRT"
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = 1.0
[time]
steps = 20
[checkpoint]
every = 10
)";
  ASSERT_EQ(run({program("plexus").string(), "run", (dir / "scene.toml").string(), "--out", (dir / "original").string()},
                dir / "original.log"),
            0)
      << read_text(dir / "original.log");
  for (const bool notch : {false, true}) {
    const fs::path copy = dir / (notch ? "notched" : "intact");
    copy_run(dir / "original", copy);
    if (notch) write_channel_png(copy / "geometry" / "channel.png", true);
    const std::string before = read_text(copy / "coupler.log");
    const int status = run({program("plexus").string(), "run", "--restart", copy.string()}, copy.string() + ".log");
    const std::string log = read_text(copy.string() + ".log");
    if (!notch) {
      EXPECT_EQ(status, 0) << log;
      continue;
    }
    EXPECT_EQ(status, 1) << log;
    EXPECT_NE(log.find("was taken with another scene"), std::string::npos) << log;
    EXPECT_NE(log.find("the files it reads"), std::string::npos) << log;
    EXPECT_EQ(read_text(copy / "coupler.log"), before) << "a process started";
  }
}

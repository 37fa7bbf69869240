// Checkpoint manifests and the restart's verification (docs/output.md, "Checkpoints"; issue 12):
// a checkpoint as the coupler writes it verifies, and every tampering the issue lists is refused
// before any process starts, with a message naming the cause: populations scaled by 1.5 (SHA-256),
// the coupler's step set to 10^12 or -5, a coupler step that disagrees with the participants', NaN
// populations, a `latest` that leads out of checkpoints/ (`../../etc`, a symlink), another scene.
//
// Mutations watched failing (each applied to io/src/manifest.cpp or io/src/names.cpp, the test
// rebuilt and run, then reverted):
//   - the SHA-256 comparison in verify_checkpoint dropped      -> ScaledPopulationsAreRefusedByTheirChecksum
//   - the step range check (0 <= step <= 2^53) dropped          -> ...StepMinusFive, ...StepBeyondTheRun
//   - the last_step comparison dropped                          -> CouplerStepTenToTheTwelveIsRefused
//   - the `step` attribute comparison of participant files dropped -> ACouplerStepDisagreeingWith...
//   - the float64 finiteness scan dropped                       -> NanPopulationsAreRefused...
//   - inside() accepting any name (why_not_plain returning "")  -> LatestLeadingOutIsRefused
//   - the weakly_canonical containment check in inside() dropped -> ...SymlinkOut
//   - std::isnormal dropped from the dt check (5e-324 accepted)  -> AbsurdTimeStepsInTheManifestAreRefused
#include "error_message.hpp"
#include "io_test_support.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/checkpoint.hpp>
#include <plexus/io/checksum.hpp>
#include <plexus/io/files.hpp>
#include <plexus/io/manifest.hpp>
#include <plexus/io/names.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

namespace plexus::io {
namespace {

namespace fs = std::filesystem;
using test::error_message;

constexpr double dt = 1e-7;
const std::string scene_hash(64, 'a');

// One participant's or the coupler's part of a checkpoint, as the programs write it.
struct Parts {
  std::int64_t coupler_step = 100, fluid_step = 100, membrane_step = 100;
  std::vector<double> populations = std::vector<double>(19 * 8, 1.0 / 19);
};

void write_parts(const fs::path& dir, const Parts& p) {
  fs::create_directories(dir);
  {
    CheckpointWriter w(dir / "fluid.h5");
    w.write("populations", p.populations, {p.populations.size()});
    w.set_attribute("steps_done", p.fluid_step);
    w.set_attribute("step", p.fluid_step);
    w.commit();
  }
  {
    CheckpointWriter w(dir / "membrane_0.h5");
    const std::vector<double> x{0, 0, 0, 1e-6, 0, 0, 0, 1e-6, 0};
    w.write("cell_0", x, {3, 3});
    w.set_attribute("step", p.membrane_step);
    w.set_attribute("time", static_cast<double>(p.membrane_step) * dt);
    w.commit();
  }
  CheckpointWriter w(dir / "coupler.h5");
  w.set_attribute("step", p.coupler_step);
  w.set_attribute("time", static_cast<double>(p.coupler_step) * dt);
  w.set_attribute("dt", dt);
  w.commit();
}

// The manifest as StepLoop::checkpoint writes it, with the checksums of the files as they are now.
void write_manifest(const fs::path& dir, std::int64_t step) {
  write_checkpoint_manifest(dir, {step, static_cast<double>(step) * dt, dt, scene_hash,
                                  {{"coupler", "coupler.h5", ""}, {"fluid", "fluid.h5", ""},
                                   {"membrane/0", "membrane_0.h5", ""}}});
}

// A run directory whose checkpoints/latest points at an intact checkpoint of step 100.
fs::path intact_run(const Parts& parts = {}) {
  const fs::path run = test::scratch_directory();
  const fs::path dir = run / "checkpoints" / checkpoint_directory_name(100);
  write_parts(dir, parts);
  write_manifest(dir, 100);
  write_file_atomically(run / "checkpoints" / "latest", checkpoint_directory_name(100) + "\n");
  return run;
}

fs::path step_dir(const fs::path& run) { return run / "checkpoints" / checkpoint_directory_name(100); }

const RestartExpectations expected{scene_hash, {"fluid", "membrane/0"}, 200, std::nullopt};

std::string refusal(const fs::path& run, const RestartExpectations& e = expected) {
  return error_message([&] { verify_checkpoint(run, e); });
}

TEST(CheckpointManifest, AnIntactCheckpointVerifies) {
  const fs::path run = intact_run();
  const VerifiedCheckpoint c = verify_checkpoint(run, expected);
  EXPECT_EQ(c.step, 100);
  EXPECT_EQ(c.dt, dt);
  EXPECT_EQ(c.time, 100 * dt);
  EXPECT_EQ(c.directory, step_dir(run));
  // The manifest holds what sha256sum prints for each file.
  const CheckpointManifest m = read_checkpoint_manifest(step_dir(run));
  ASSERT_EQ(m.files.size(), 3u);
  EXPECT_EQ(m.files[1].role, "fluid");
  EXPECT_EQ(m.files[1].sha256, sha256_file(step_dir(run) / "fluid.h5"));
  const auto sha = test::run("sha256sum " + (step_dir(run) / "fluid.h5").string());
  EXPECT_EQ(sha.output.substr(0, 64), m.files[1].sha256);
  EXPECT_FALSE(fs::exists(step_dir(run) / "manifest.txt.tmp"));
}

TEST(CheckpointManifest, Sha256OfKnownText) {
  const std::string abc = "abc";  // FIPS 180-2, appendix B.1
  EXPECT_EQ(sha256_hex(std::as_bytes(std::span<const char>(abc.data(), abc.size()))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(CheckpointManifest, ScaledPopulationsAreRefusedByTheirChecksum) {
  const fs::path run = intact_run();
  Parts scaled;
  for (double& f : scaled.populations) f *= 1.5;
  write_parts(step_dir(run), scaled);  // the files rewritten, the manifest left as it was
  const std::string m = refusal(run);
  EXPECT_NE(m.find("fluid's file fluid.h5 was changed after it was written"), std::string::npos) << m;
  EXPECT_NE(m.find("fix:"), std::string::npos) << m;
}

TEST(CheckpointManifest, CouplerStepTenToTheTwelveIsRefused) {
  // Edited alone, coupler.h5 fails its checksum.
  {
    const fs::path run = intact_run();
    Parts p;
    p.coupler_step = 1'000'000'000'000;
    write_parts(step_dir(run), p);
    EXPECT_NE(refusal(run).find("coupler's file coupler.h5 was changed"), std::string::npos) << refusal(run);
  }
  // A whole checkpoint made consistent at step 10^12 is after the run's last step (200).
  const fs::path run = test::scratch_directory() / "consistent";
  const std::int64_t step = 1'000'000'000'000;
  const fs::path dir = run / "checkpoints" / checkpoint_directory_name(step);
  write_parts(dir, {step, step, step});
  write_manifest(dir, step);
  write_file_atomically(run / "checkpoints" / "latest", checkpoint_directory_name(step) + "\n");
  const std::string m = refusal(run);
  EXPECT_NE(m.find("after the run's last step 200"), std::string::npos) << m;
}

TEST(CheckpointManifest, CouplerStepMinusFiveIsRefused) {
  // coupler.h5 at -5 with the checksums recomputed: it disagrees with the manifest.
  {
    const fs::path run = intact_run({-5, 100, 100});
    const std::string m = refusal(run);
    EXPECT_NE(m.find("coupler's coupler.h5 holds step -5, the manifest 100"), std::string::npos) << m;
  }
  // The manifest itself at -5.
  const fs::path run = intact_run();
  write_manifest(step_dir(run), -5);
  const std::string m = refusal(run);
  EXPECT_NE(m.find("is of step -5, outside 0 to 2^53"), std::string::npos) << m;
}

TEST(CheckpointManifest, ACouplerStepDisagreeingWithTheParticipantsIsRefused) {
  const fs::path run = intact_run({100, 90, 100});
  const std::string m = refusal(run);
  EXPECT_NE(m.find("fluid's fluid.h5 holds step 90, the manifest 100"), std::string::npos) << m;
  const fs::path other = intact_run({100, 100, 110});
  EXPECT_NE(refusal(other).find("membrane/0's membrane_0.h5 holds step 110"), std::string::npos) << refusal(other);
}

TEST(CheckpointManifest, NanPopulationsAreRefusedNamingTheFileAndIndex) {
  Parts p;
  p.populations[37] = std::nan("");
  const fs::path run = intact_run(p);  // written so by a diverged run: the checksums match
  const std::string m = refusal(run);
  EXPECT_NE(m.find("fluid's fluid.h5 holds nan in 'populations' at index 37"), std::string::npos) << m;
}

TEST(CheckpointManifest, LatestLeadingOutIsRefused) {
  for (const std::string name : {"../../etc", "..", "/etc", "step_1/../../x", ""}) {
    const fs::path run = intact_run();
    write_file_atomically(run / "checkpoints" / "latest", name + "\n");
    const std::string m = refusal(run);
    EXPECT_TRUE(m.find("checkpoint name") != std::string::npos || m.find("missing or empty") != std::string::npos)
        << name << ": " << m;
  }
}

TEST(CheckpointManifest, LatestLeadingOutThroughASymlinkOutIsRefused) {
  const fs::path run = intact_run();
  const fs::path outside = run.parent_path() / (run.filename().string() + "-elsewhere");
  fs::remove_all(outside);
  fs::rename(step_dir(run), outside);
  fs::create_directory_symlink(outside, step_dir(run));
  const std::string m = refusal(run);
  EXPECT_NE(m.find("outside"), std::string::npos) << m;
}

TEST(CheckpointManifest, ACheckpointOfAnotherSceneOrWithoutManifestIsRefused) {
  const fs::path run = intact_run();
  RestartExpectations other = expected;
  other.scene_sha256 = std::string(64, 'b');
  EXPECT_NE(refusal(run, other).find("was taken with another scene"), std::string::npos) << refusal(run, other);
  other = expected;
  other.roles.push_back("membrane/1");
  EXPECT_NE(refusal(run, other).find("has no file of membrane/1"), std::string::npos) << refusal(run, other);
  fs::remove(step_dir(run) / manifest_file_name);
  EXPECT_NE(refusal(run).find("has no manifest.txt"), std::string::npos) << refusal(run);
}

TEST(CheckpointManifest, AbsurdTimeStepsInTheManifestAreRefused) {
  for (const double bad : {0.0, -1e-7, 5e-324, std::numeric_limits<double>::infinity(), std::nan("")}) {
    const fs::path run = intact_run();
    write_checkpoint_manifest(step_dir(run), {100, 100 * dt, bad, scene_hash,
                                              {{"coupler", "coupler.h5", ""}, {"fluid", "fluid.h5", ""},
                                               {"membrane/0", "membrane_0.h5", ""}}});
    EXPECT_NE(refusal(run).find("not a finite positive (normal) number"), std::string::npos) << bad << ": " << refusal(run);
  }
}

TEST(CheckpointManifest, WriterRefusesNamesOutsideTheDirectory) {
  const fs::path dir = test::scratch_directory();
  for (const std::string name : {"../coupler.h5", "/etc/passwd", "a/b.h5", ".."}) {
    const std::string m = error_message([&] { write_checkpoint_manifest(dir, {1, dt, dt, scene_hash, {{"fluid", name, ""}}}); });
    EXPECT_NE(m.find("fluid gave the checkpoint file"), std::string::npos) << name << ": " << m;
  }
}

TEST(FileNames, PlainNamesAndRelativePaths) {
  EXPECT_TRUE(is_plain_file_name("fluid.h5"));
  EXPECT_TRUE(is_plain_relative_path("geometry/plexus.png"));
  for (const char* bad : {"", ".", "..", "a/b", "/abs", "a\\b", "a\nb"}) EXPECT_FALSE(is_plain_file_name(bad)) << bad;
  for (const char* bad : {"", "/abs", "../x", "a/../../x", "a//b", "a/", "./a"})
    EXPECT_FALSE(is_plain_relative_path(bad)) << bad;
  EXPECT_FALSE(is_plain_relative_path(std::string("a\0b", 3)));
}

}  // namespace
}  // namespace plexus::io

// The launcher's supervision (coupler/launcher/process.hpp): the culprit of a failed run is the
// process the coupler's fault line names, not the first process to exit; logs are the owner's.
// Each test names the mutation it was watched failing under.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <fstream>

#include "process.hpp"

namespace fs = std::filesystem;
using namespace plexus::launcher;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("plexus-launcher-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

Child sh(const std::string& role, const std::string& script, const fs::path& log) {
  return spawn(role, {"/bin/sh", "-c", script}, log);
}

}  // namespace

// Watched failing (this session): with culprit_named_by() returning "" (every case but the last).
TEST(Launcher, TheCouplersFaultLineNamesTheCulprit) {
  EXPECT_EQ(culprit_named_by("coupler: run aborted: membrane/0 at step 3: peer lost: membrane/0"), "membrane/0");
  EXPECT_EQ(culprit_named_by("coupler: run aborted: fluid, membrane/0 at step 0: did not complete"), "fluid");
  EXPECT_EQ(culprit_named_by("coupler: run aborted: coupler (an internal error): x"), "coupler");
  EXPECT_EQ(culprit_named_by("fluid: run aborted by membrane/0: x"), "");
}

// The membrane exits first (told by the coupler), but the coupler named the fluid: the fluid is
// the first failure. Watched failing (this session): with the reordering at the end of
// supervise() removed (the first failure is membrane/0, the first to exit).
TEST(Launcher, CulpritIsTheProcessTheCouplerNamesNotTheFirstToExit) {
  const fs::path dir = scratch("culprit");
  std::vector<Child> children;
  children.push_back(sh("coupler",
                        "sleep 0.3; echo 'coupler: run aborted: fluid at step 7: no VELOCITIES within 5 s'; "
                        "sleep 0.7; exit 1",
                        dir / "coupler.log"));
  children.push_back(sh("fluid", "sleep 1.5; exit 1", dir / "fluid.log"));
  children.push_back(sh("membrane/0", "sleep 0.5; exit 1", dir / "membrane.log"));
  const auto failed = supervise(children, 5);
  ASSERT_EQ(failed.size(), 3u);
  EXPECT_EQ(failed.front(), "fluid");
}

// Without a fault line the old order holds: the first to exit non-zero. Watched failing (this
// session): with the coupler taken as the culprit when it names none (the first failure is coupler).
TEST(Launcher, WithoutAFaultLineTheFirstToExitIsFirst) {
  const fs::path dir = scratch("first-exit");
  std::vector<Child> children;
  children.push_back(sh("coupler", "sleep 0.6; exit 1", dir / "coupler.log"));
  children.push_back(sh("fluid", "sleep 0.2; exit 3", dir / "fluid.log"));
  const auto failed = supervise(children, 5);
  ASSERT_EQ(failed.size(), 2u);
  EXPECT_EQ(failed.front(), "fluid");
}

// Logs hold the session id (the coupler prints it): mode 0600, also over an older 0644 log.
// Watched failing (this session): with the log opened 0644 and no fchmod (mode 0644).
TEST(Launcher, LogsAreNotWorldReadable) {
  const fs::path dir = scratch("logs");
  const fs::path log = dir / "coupler.log";
  { std::ofstream(log) << "old\n"; }
  fs::permissions(log, fs::perms(0644));
  std::vector<Child> children;
  children.push_back(sh("coupler", "echo 'coupler: listening on ipc://x (session 42)'", log));
  EXPECT_TRUE(supervise(children, 5).empty());
  struct stat st{};
  ASSERT_EQ(stat(log.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

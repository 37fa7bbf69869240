// Faults of a coupled run through `plexus run` (DESIGN.md "Faults"): a participant killed with
// SIGKILL or frozen with SIGSTOP, the coupler frozen, and a fluid that goes unstable. After each,
// every process exits non-zero within 10 s, the output names the process at fault and the step,
// and every HDF5 file and XDMF index written before the fault reads back.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <thread>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;
using namespace std::chrono_literals;

namespace {

constexpr auto fault_deadline = 10s;  // every process gone this long after the fault
constexpr std::int64_t output_every = 10;

std::string snapshot(const char* kind, std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "%s_%08lld.h5", kind, static_cast<long long>(step));
  return name;
}

bool wait_for_file(const fs::path& path, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!fs::exists(path)) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

std::vector<std::string> command_line(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline", std::ios::binary);
  std::vector<std::string> args;
  std::string a;
  while (std::getline(in, a, '\0')) args.push_back(a);
  return args;
}

// The process running `program` with `out` on its command line (plexus-coupler --out OUT,
// the participants --connect ipc://OUT/coupler.sock), found in /proc; -1 if none.
pid_t find_process(const std::string& program, const fs::path& out) {
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (!std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    const pid_t pid = std::stoi(name);
    const auto args = command_line(pid);
    if (args.empty() || fs::path(args[0]).filename() != program) continue;
    if (std::any_of(args.begin() + 1, args.end(),
                    [&](const std::string& s) { return s.find(out.string()) != std::string::npos; }))
      return pid;
  }
  return -1;
}

bool alive(pid_t pid) { return kill(pid, 0) == 0; }

// The coupler and participants of one run, killed at the end of the test whatever happened
// (they run in process groups of their own, out of reach of the launcher's Child).
struct RunProcesses {
  std::map<std::string, pid_t> pids;
  ~RunProcesses() {
    for (const auto& [program, pid] : pids)
      if (pid > 0 && alive(pid)) {
        kill(pid, SIGKILL);
        kill(pid, SIGCONT);
      }
  }
};

RunProcesses find_run_processes(const fs::path& out, bool membrane) {
  RunProcesses r;
  std::vector<std::string> programs{"plexus-coupler", "plexus-fluid"};
  if (membrane) programs.push_back("plexus-membrane");
  for (const auto& p : programs) r.pids[p] = find_process(p, out);
  return r;
}

// Every *.h5 and *.xdmf of the run directory reads back (test_faults_outputs.py).
void expect_outputs_readable(const fs::path& out, const fs::path& log) {
  const fs::path script = fs::path(PLEXUS_SOURCE_DIR) / "tests" / "coupler" / "test_faults_outputs.py";
  EXPECT_EQ(run({"/usr/bin/python3", script.string(), out.string()}, log, 60s), 0) << read_text(log);
}

// The step named in "<origin> at step N" of the coupler's fault line; -1 if absent.
long long fault_step(const std::string& text, const std::string& origin) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(origin + " at step ([0-9]+)"))) return -1;
  return std::stoll(m[1]);
}

struct Fault {
  std::string victim;  // program to signal
  int sig;
};

struct FaultOutcome {
  long long step_written = -1;  // the last snapshot step on disk when the fault was made
  std::string launcher;         // the launcher's output
  std::string coupler;          // coupler.log of the run directory
};

// Starts the capsule scene (configs/capsule_shear.toml, far more steps than it will run, output
// every 10 steps), waits until the snapshot of step 20 is written, signals the victim, then
// expects every process gone within 10 s with non-zero statuses and the outputs readable.
FaultOutcome fault_mid_run(const std::string& name, const Fault& fault) {
  const fs::path dir = fresh_directory(name);
  const fs::path scene = capsule_scene(dir, 100000, output_every, 0);
  const fs::path out = dir / "run";
  FaultOutcome r;
  Child launcher({program("plexus").string(), "run", scene.string(), "--out", out.string()}, dir / "plexus.log");
  const bool mid_run = wait_for_file(out / snapshot("cells", 2 * output_every), 40s);
  RunProcesses processes = find_run_processes(out, true);
  EXPECT_TRUE(mid_run) << read_text(dir / "plexus.log");
  for (const auto& [program, pid] : processes.pids) EXPECT_GT(pid, 0) << program << " not found in /proc";
  if (!mid_run || processes.pids.at(fault.victim) <= 0) return r;
  r.step_written = 0;
  while (fs::exists(out / snapshot("cells", r.step_written + output_every))) r.step_written += output_every;

  kill(processes.pids.at(fault.victim), fault.sig);
  const int status = launcher.wait(fault_deadline);
  EXPECT_NE(status, -1) << "the launcher still ran " << fault_deadline.count() << " s after the fault";
  EXPECT_NE(status, 0);
  for (const auto& [program, pid] : processes.pids)
    EXPECT_FALSE(alive(pid)) << program << " still runs after the launcher exited";
  r.launcher = read_text(dir / "plexus.log");
  r.coupler = read_text(out / "coupler.log");
  // Each process exited non-zero (the launcher reports every non-zero status).
  for (const char* role : {"coupler", "fluid", "membrane/0"})
    EXPECT_NE(r.launcher.find(std::string("plexus: ") + role + " exited with status "), std::string::npos)
        << role << "\n" << r.launcher;
  expect_outputs_readable(out, dir / "outputs.log");
  return r;
}

// A participant lost to `fault` mid-run: the launcher reports `exit` (how it ended) and names it
// as the first failure; the coupler names it and the step it was in, in the launcher's output
// and in its own log.
void expect_participant_fault_reported(const std::string& name, const Fault& fault, const std::string& exit,
                                       const std::string& role, const std::string& first_failure) {
  const FaultOutcome r = fault_mid_run(name, fault);
  EXPECT_NE(r.launcher.find("plexus: " + role + " " + exit), std::string::npos) << r.launcher;
  ASSERT_GE(r.step_written, 2 * output_every) << r.launcher;
  EXPECT_NE(r.launcher.find("(first failure: " + first_failure + ")"), std::string::npos) << r.launcher;
  EXPECT_GE(fault_step(r.launcher, "coupler: run aborted: " + role), r.step_written) << r.launcher;
  EXPECT_GE(fault_step(r.coupler, "coupler: run aborted: " + role), r.step_written) << r.coupler;
}

TEST(Faults, FluidKilledMidRun) {
  expect_participant_fault_reported("fault-kill-fluid", {"plexus-fluid", SIGKILL}, "exited with status 137",
                                    "fluid", "fluid");
}

TEST(Faults, MembraneKilledMidRun) {
  expect_participant_fault_reported("fault-kill-membrane", {"plexus-membrane", SIGKILL}, "exited with status 137",
                                    "membrane/0", "membrane/0");
}

// A frozen membrane keeps its socket open: the coupler finds it by its silent heartbeat, the
// launcher kills it (SIGTERM cannot reach a stopped process).
TEST(Faults, MembraneStoppedMidRun) {
  expect_participant_fault_reported("fault-stop-membrane", {"plexus-membrane", SIGSTOP}, "was stopped by signal",
                                    "membrane/0", "membrane/0 (stopped)");
}

// A frozen coupler: each participant loses it by heartbeat and says at which step; the
// launcher names the stopped coupler first.
TEST(Faults, CouplerStoppedMidRun) {
  const FaultOutcome r = fault_mid_run("fault-stop-coupler", {"plexus-coupler", SIGSTOP});
  ASSERT_GE(r.step_written, 2 * output_every) << r.launcher;
  EXPECT_NE(r.launcher.find("(first failure: coupler (stopped))"), std::string::npos) << r.launcher;
  for (const char* role : {"fluid", "membrane/0"}) {
    std::smatch m;
    const std::regex lost("\\[" + std::string(role) + "\\] [^\\n]*peer lost: coupler \\(last seen at step ([0-9]+)\\)");
    ASSERT_TRUE(std::regex_search(r.launcher, m, lost)) << role << "\n" << r.launcher;
    EXPECT_GE(std::stoll(m[1]), r.step_written) << role;
  }
}

// Plane Poiseuille flow driven by a body force far too strong for tau = 0.51: the steady peak
// velocity g H^2 / (8 nu) would be ~10^3 in lattice units. No velocity is given, so the static
// Mach check passes; the fluid's stability check (every 50 steps, fluid/src/lbm_solver.cpp)
// must stop the run. `ranks`: extra arguments of plexus run (the fluid on several ranks).
struct Unstable {
  long long step = 0;
  std::string cell, mach;
};
Unstable unstable_flow_stops(const std::string& name, const std::vector<std::string>& ranks) {
  const fs::path dir = fresh_directory(name);
  const fs::path scene = dir / "unstable.toml";
  std::ofstream(scene) << box_channel_scene("unstable-channel", R"(["8 um", "4 um", "20 um"])", "BGK", "0.51")
                       << R"(body_force = ["1e11 N/m^3", "0 N/m^3", "0 N/m^3"]
[time]
steps = 5000
[output]
every = 10
fluid = ["velocity"]
)";
  Unstable found;
  EXPECT_EQ(run({program("plexus").string(), "check", scene.string()}, dir / "check.log", 30s), 0)
      << read_text(dir / "check.log");
  const fs::path out = dir / "run";
  std::vector<std::string> command{program("plexus").string(), "run", scene.string(), "--out", out.string()};
  command.insert(command.end(), ranks.begin(), ranks.end());
  const int status = run(command, dir / "plexus.log", 50s);
  const std::string output = read_text(dir / "plexus.log");
  if (!ranks.empty()) {
    EXPECT_NE(read_text(out / "fluid.log").find("fluid: " + ranks.back() + " ranks"), std::string::npos)
        << read_text(out / "fluid.log");
  }
  EXPECT_NE(status, -1) << output;
  EXPECT_NE(status, 0) << output;
  std::smatch m;
  if (!std::regex_search(output, m,
                         std::regex("fluid unstable at step ([0-9]+), cell \\(([0-9]+, [0-9]+, [0-9]+)\\): "
                                    "local Mach number ([0-9.e+-]+) > limit 0.1; fix: [^\\n]*tau"))) {
    ADD_FAILURE() << output;
    return found;
  }
  found = {std::stoll(m[1]), m[2], m[3]};
  EXPECT_EQ(found.step % 50, 0) << "checked every 50 steps";
  const double mach = std::stod(found.mach);
  EXPECT_GT(mach, 0.1);
  EXPECT_GE(fault_step(output, "coupler: run aborted: fluid"), found.step - 1) << output;

  // The last field dump, under <run>/instability/, holds the offending velocity: its largest
  // |u| / c_s in lattice units (u dt / dx) is the reported Mach number.
  const fs::path dump = out / "instability" / snapshot("fluid", found.step);
  EXPECT_TRUE(fs::exists(dump)) << output;
  if (!fs::exists(dump)) return found;
  const auto u = read_dataset(dump, "/velocity");
  const double nu = 1.2e-3 / 1025, dx = 1e-6, dt = (0.51 - 0.5) / 3 * dx * dx / nu;
  double peak = 0;
  for (std::size_t i = 0; i + 2 < u.size(); i += 3) peak = std::max(peak, std::hypot(u[i], u[i + 1], u[i + 2]));
  EXPECT_NEAR(peak * dt / dx / std::sqrt(1.0 / 3.0), mach, 0.01 * mach);
  expect_outputs_readable(out, dir / "outputs.log");
  return found;
}

TEST(Faults, UnstableFlowStopsWithStepLocationValueAndFix) { unstable_flow_stops("fault-unstable", {}); }

#ifdef PLEXUS_MPIEXEC
// The same on two fluid ranks: the stability check is a reduction over the ranks (FluidRanks::
// worst_cell) and the dump is written in bands (FluidTeam::write_fields); the step, the cell and
// the Mach number are the one process's, digit for digit. Mutation run: each rank keeping its
// own worst cell (`worst_ = solver.worst_cell()` in fluid/app/team.cpp instead of the reduction
// ranks_->worst_cell()) makes rank 0 report cell (0, 0, 2) for the one process's (0, 0, 17).
TEST(Faults, UnstableFlowOnTwoFluidRanksStopsAsOneProcessDoes) {
  const Unstable one = unstable_flow_stops("fault-unstable-one", {});
  const Unstable two = unstable_flow_stops("fault-unstable-ranks", {"--fluid-ranks", "2"});
  EXPECT_EQ(two.step, one.step);
  EXPECT_EQ(two.cell, one.cell);
  EXPECT_EQ(two.mach, one.mach);
}
#endif

}  // namespace

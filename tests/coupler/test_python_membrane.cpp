// The Python spring membrane (python/spring_membrane.py) in place of plexus-membrane: the
// C++ coupler and fluid run tests/coupler/scenes/python_shear.toml with it (docs/replace_membrane.md).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path bin_dir = fs::path(PLEXUS_BINARY_DIR) / "bin";
const fs::path source_dir = PLEXUS_SOURCE_DIR;

struct Process {
  std::string name;
  pid_t pid = -1;
  int status = -1;  // exit code once reaped, 128 + signal if killed
};

// Starts argv with stdout and stderr to log, on one OpenMP thread (the grid is tiny and the
// three processes share the machine).
Process start(const std::string& name, const std::vector<std::string>& argv, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    setenv("OMP_NUM_THREADS", "1", 1);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  return {name, pid};
}

// Reaps every process; those still running at the deadline are killed. True if all exited in time.
bool wait_all(std::vector<Process>& ps, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  std::size_t running = ps.size();
  while (running > 0 && std::chrono::steady_clock::now() < deadline) {
    for (auto& p : ps) {
      int status = 0;
      if (p.status < 0 && waitpid(p.pid, &status, WNOHANG) == p.pid) {
        p.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        --running;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (auto& p : ps)
    if (p.status < 0) {
      kill(p.pid, SIGKILL);
      int status = 0;
      waitpid(p.pid, &status, 0);
      p.status = 128 + SIGKILL;
    }
  return running == 0;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Rows of a CSV with a header line.
std::vector<std::vector<double>> read_rows(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

class PythonMembrane : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/plexus-pymem-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ignored;
    if (!HasFailure()) fs::remove_all(dir_, ignored);
  }
  fs::path dir_;
};

// The shear scene run with the Python membrane; with `reference_meshes`, `plexus meshes` first
// writes the cell's reference mesh into the run directory as plexus run does (docs/protocol.md
// 4.1.2), so the coupler attaches it and the Python membrane takes its cell from it instead of its
// own icosphere.
void run_and_check(const fs::path& dir_, bool reference_meshes) {
  const std::string endpoint = "ipc://" + (dir_ / "coupler.sock").string();
  const fs::path run = dir_ / "run";
  const fs::path scene = source_dir / "tests/coupler/scenes/python_shear.toml";
  if (reference_meshes) {
    std::vector<Process> meshes{
        start("meshes", {(bin_dir / "plexus").string(), "meshes", scene.string(), "--out", run.string()},
              dir_ / "meshes.log")};
    ASSERT_TRUE(wait_all(meshes, std::chrono::seconds(20)));
    ASSERT_EQ(meshes[0].status, 0) << read_text(dir_ / "meshes.log");
    ASSERT_TRUE(fs::is_regular_file(run / "reference_meshes/cell_0.ply")) << read_text(dir_ / "meshes.log");
  }
  std::vector<Process> ps;
  ps.push_back(start("coupler",
                     {(bin_dir / "plexus-coupler").string(), "--scene",
                      scene.string(), "--out", run.string(),
                      "--endpoint", endpoint},
                     dir_ / "coupler.log"));
  ps.push_back(start("fluid", {(bin_dir / "plexus-fluid").string(), "--connect", endpoint}, dir_ / "fluid.log"));
  ps.push_back(start("membrane/0",
                     {"/usr/bin/python3", (source_dir / "python/spring_membrane.py").string(), "--connect", endpoint},
                     dir_ / "membrane.log"));
  ASSERT_TRUE(wait_all(ps, std::chrono::seconds(25))) << "the run did not end within 25 s; logs in " << dir_;
  for (const auto& p : ps)
    EXPECT_EQ(p.status, 0) << p.name << " failed: " << read_text(dir_ / (p.name == "membrane/0" ? "membrane.log" : p.name + ".log"));

  // The coupler logs the HELLO's software_version of each participant.
  EXPECT_NE(read_text(dir_ / "coupler.log").find("membrane/0 joined (spring_membrane.py 1.0 (Python 3."),
            std::string::npos)
      << read_text(dir_ / "coupler.log");

  // OUTPUT every 100 steps of 300: t = 0, 100, 200, 300 dt; a checkpoint at step 200.
  const auto rows = read_rows(run / "cell_0.csv");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_TRUE(fs::exists(run / "checkpoints/step_0000000200/membrane_0.npy"));
  const double radius = 3e-6, dx = 1e-6;
  // The 642-node icosphere inscribed in the sphere holds 0.9914 of 4/3 pi R^3.
  const double sphere = 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  EXPECT_NEAR(rows[0][4] / sphere, 1.0, 0.01);
  for (const auto& r : rows) {
    // The volume penalty holds the volume within 1 % against the leak of the immersed boundary.
    EXPECT_NEAR(r[4] / rows[0][4], 1.0, 0.01) << "t = " << r[0];
    // The cell sits at the centre of the Couette flow, where u = 0: the flow has no component
    // across the walls or along y, so the centroid stays at that height and y. (Along x the
    // current fluid lets it drift by 0.03 dx in 300 steps; docs/replace_membrane.md.)
    EXPECT_NEAR(r[2], 6e-6, 1e-3 * dx);
    EXPECT_NEAR(r[3], 8e-6, 1e-3 * dx);
  }
  // The walls shear the cell: its surface area grows (a sphere is the least area for its volume).
  EXPECT_GT(rows.back()[5], rows[0][5] * (1 + 1e-4));
  EXPECT_EQ(read_text(dir_ / "membrane.log").find("cells from the WELCOME's reference meshes") != std::string::npos,
            reference_meshes)
      << read_text(dir_ / "membrane.log");
}

TEST_F(PythonMembrane, RunsTheShearSceneWithTheCppCouplerAndFluid) { run_and_check(dir_, false); }

// Watched failing with spring_membrane.py ignoring the attachments (no log line); fails too if
// the coupler does not attach the mesh it finds in the run directory.
TEST_F(PythonMembrane, TakesItsCellFromTheReferenceMesh) { run_and_check(dir_, true); }

}  // namespace

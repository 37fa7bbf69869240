#include "test_coupled_support.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <hdf5.h>
#include <toml++/toml.h>

namespace fs = std::filesystem;

namespace plexus::test {

fs::path program(const std::string& name) { return fs::path(PLEXUS_BINARY_DIR) / "bin" / name; }

fs::path capsule_scene(const fs::path& dir, std::int64_t steps, std::int64_t output_every,
                       std::int64_t checkpoint_every, const std::string& endpoint) {
  toml::table scene = toml::parse_file((fs::path(PLEXUS_SOURCE_DIR) / "configs" / "capsule_shear.toml").string());
  scene.insert_or_assign("time", toml::table{{"steps", steps}});
  scene.erase("output");
  scene.erase("checkpoint");
  if (output_every > 0)
    scene.insert_or_assign("output", toml::table{{"every", output_every},
                                                 {"fluid", toml::array{"velocity"}},
                                                 {"cells", true}});
  if (checkpoint_every > 0) scene.insert_or_assign("checkpoint", toml::table{{"every", checkpoint_every}});
  if (!endpoint.empty()) scene.insert_or_assign("coupling", toml::table{{"endpoint", endpoint}});
  fs::create_directories(dir);
  const fs::path path = dir / "capsule_shear.toml";
  std::ofstream(path) << scene << "\n";
  return path;
}

std::string box_channel_scene(const std::string& name, const std::string& size, const std::string& collision,
                              const std::string& tau, const std::string& inlet_peak_velocity) {
  const bool inlet = !inlet_peak_velocity.empty();
  std::ostringstream s;
  s << "[scene]\n"
    << "name = \"" << name << "\"\n"
    << "[domain]\n"
    << "dx = \"1 um\"\n"
    << "size = " << size << "\n"
    << "[geometry]\n"
    << "shape = \"box\"\n"
    << "[boundaries]\n"
    << "x = \"" << (inlet ? "inlet-outlet" : "periodic") << "\"\n"
    << "y = \"periodic\"\n"
    << "z = \"walls\"\n";
  if (inlet) s << "peak_velocity = \"" << inlet_peak_velocity << "\"\n";
  s << "[fluid]\n"
    << "lattice = \"D3Q19\"\n"
    << "collision = \"" << collision << "\"\n"
    << "density = \"1025 kg/m^3\"\n"
    << "viscosity = \"1.2 mPa*s\"\n"
    << "tau = " << tau << "\n";
  return s.str();
}

std::string seed_channel_scene(const SeedChannel& c) {
  std::ostringstream s;
  s.precision(17);
  s << box_channel_scene(c.name, "[\"40 um\", \"16 um\", \"6 um\"]", "TRT", std::to_string(c.tau), "60 um/s");
  // box_channel_scene is periodic in y; the probe channel has walls there too.
  std::string text = s.str();
  text.replace(text.find("y = \"periodic\""), 14, "y = \"walls\"");
  std::ostringstream t;
  t.precision(17);
  t << text << "[membrane]\nlaw = \"skalak\"\nparameters = \"seed\"\nupdate = \"" << c.update << "\"\n"
    << "[[cells]]\nshape = \"zebrafish\"\nsubdivisions = " << c.subdivisions << "\ncenter = [\"20 um\", \""
    << c.center_y_um << " um\", \"3 um\"]\n"
    << "[time]\nduration = \"" << c.duration << "\"\n[output]\ninterval = \"" << c.interval << "\"\n";
  if (!c.fluid_output.empty()) t << "fluid = " << c.fluid_output << "\n";
  return t.str();
}

Child::Child(const std::vector<std::string>& argv, const fs::path& log) {
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot create " + log.string());
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    setpgid(0, 0);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  setpgid(pid_, pid_);
  close(fd);
}

Child::~Child() {
  if (pid_ > 0) {
    kill(-pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

int Child::wait(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    if (std::chrono::steady_clock::now() > deadline) {
      kill(-pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void Child::signal(int sig) const {
  if (pid_ > 0) kill(pid_, sig);
}

int run(const std::vector<std::string>& argv, const fs::path& log, std::chrono::milliseconds timeout) {
  Child child(argv, log);
  return child.wait(timeout);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::vector<double>> read_csv_rows(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream fields(line);
    std::string f;
    while (std::getline(fields, f, ',')) row.push_back(std::stod(f));
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<double> read_dataset(const fs::path& file, const std::string& name) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot open " + file.string());
  const hid_t d = H5Dopen2(f, name.c_str(), H5P_DEFAULT);
  if (d < 0) {
    H5Fclose(f);
    throw std::runtime_error("no dataset " + name + " in " + file.string());
  }
  const hid_t space = H5Dget_space(d);
  std::vector<double> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  const herr_t status = H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
  if (status < 0) throw std::runtime_error("cannot read " + name + " in " + file.string());
  return values;
}

fs::path fresh_directory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("plexus-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<fs::path> fluid_frames(const fs::path& run) {
  std::vector<fs::path> frames;
  for (const auto& e : fs::directory_iterator(run))
    if (e.path().filename().string().rfind("fluid_", 0) == 0 && e.path().extension() == ".h5") frames.push_back(e.path());
  std::sort(frames.begin(), frames.end());
  return frames;
}

void copy_run(const fs::path& from, const fs::path& to, const std::vector<std::string>& except) {
  fs::remove_all(to);
  for (const auto& e : fs::recursive_directory_iterator(from)) {
    const fs::path target = to / fs::relative(e.path(), from);
    if (e.is_directory()) {
      fs::create_directories(target);
    } else if (e.is_regular_file() &&
               std::find(except.begin(), except.end(), e.path().filename().string()) == except.end()) {
      fs::create_directories(target.parent_path());
      fs::copy_file(e.path(), target);
    }
  }
}

}  // namespace plexus::test

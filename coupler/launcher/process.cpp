#include "process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstring>
#include <iostream>

#include "plexus/common/error.hpp"

namespace plexus::launcher {
namespace {

// On a terminal the coupler's periodic "progress:" lines overwrite each other in place (cut to the
// terminal's width, so that the carriage return reaches the line's start); every other line, and
// the log files, keep them all.
bool progress_open = false;

void print_line(const std::string& role, const std::string& line) {
  static const bool terminal = isatty(STDOUT_FILENO);
  const std::string text = "[" + role + "] " + line;
  if (terminal && line.rfind("coupler: progress:", 0) == 0) {
    winsize w{};
    const std::size_t width = ioctl(STDOUT_FILENO, TIOCGWINSZ, &w) == 0 && w.ws_col > 1 ? w.ws_col - 1 : 79;
    std::cout << "\r" << text.substr(0, width) << "\033[K";
    progress_open = true;
    return;
  }
  if (progress_open) std::cout << "\n";
  progress_open = false;
  std::cout << text << "\n";
}

void relay(Child& c, bool flush_all) {
  char buf[4096];
  for (;;) {
    const ssize_t n = read(c.output_fd, buf, sizeof buf);
    if (n <= 0) break;
    if (c.log_fd >= 0) (void)!write(c.log_fd, buf, static_cast<size_t>(n));
    c.pending.append(buf, static_cast<size_t>(n));
  }
  std::size_t start = 0, nl;
  while ((nl = c.pending.find('\n', start)) != std::string::npos) {
    const std::string line = c.pending.substr(start, nl - start);
    if (c.role == "coupler" && c.fault_line.empty() && !culprit_named_by(line).empty()) c.fault_line = line;
    print_line(c.role, line);
    start = nl + 1;
  }
  c.pending.erase(0, start);
  if (flush_all && !c.pending.empty()) {
    print_line(c.role, c.pending);
    c.pending.clear();
  }
  std::cout.flush();
}

// True when the child exited; notes stops and continues on the way.
bool reap(Child& c) {
  int status = 0;
  if (!c.running || waitpid(c.pid, &status, WNOHANG | WUNTRACED | WCONTINUED) != c.pid) return false;
  if (WIFSTOPPED(status) || WIFCONTINUED(status)) {
    c.stopped = WIFSTOPPED(status);
    if (c.stopped)
      std::cout << "plexus: " << c.role << " was stopped by signal " << WSTOPSIG(status) << " ("
                << "SIG" << sigabbrev_np(WSTOPSIG(status)) << ")\n";
    else
      std::cout << "plexus: " << c.role << " continues\n";
    return false;
  }
  c.running = false;
  c.stopped = false;
  c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  relay(c, true);
  return true;
}

}  // namespace

std::string culprit_named_by(const std::string& line) {
  const std::string prefix = "coupler: run aborted: ";
  if (!line.starts_with(prefix)) return "";
  std::string role = line.substr(prefix.size(), line.find_first_of(" ,:", prefix.size()) - prefix.size());
  return role;
}

std::filesystem::path executable_dir() {
  return std::filesystem::canonical("/proc/self/exe").parent_path();
}

Child spawn(const std::string& role, const std::vector<std::string>& argv, const std::filesystem::path& log_file) {
  int fds[2];
  if (pipe(fds) != 0) throw Error("cannot create a pipe for " + role + ": " + std::strerror(errno), "check ulimit -n");
  const pid_t pid = fork();
  if (pid < 0) throw Error("cannot start " + role + ": " + std::strerror(errno), "check the process limit (ulimit -u)");
  if (pid == 0) {
    dup2(fds[1], STDOUT_FILENO);
    dup2(fds[1], STDERR_FILENO);
    close(fds[0]);
    close(fds[1]);
    setpgid(0, 0);  // its own group: a Ctrl-C goes to the launcher, which stops the run in order
    // The processes share the cores: OpenMP threads that spin while their process waits for a
    // message would take the core from the process that is computing.
    setenv("OMP_WAIT_POLICY", "PASSIVE", 0);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "cannot execute %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  close(fds[1]);
  fcntl(fds[0], F_SETFL, O_NONBLOCK);
  Child c;
  c.role = role;
  c.pid = pid;
  c.output_fd = fds[0];
  // Logs are the owner's: the coupler's holds the session id (docs/protocol.md 8.1).
  c.log_fd = open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (c.log_fd >= 0) fchmod(c.log_fd, 0600);  // also a log left by an earlier run
  c.running = true;
  return c;
}

namespace {
volatile sig_atomic_t interrupted = 0;
void on_signal(int) { interrupted = 1; }
}  // namespace

std::vector<std::string> supervise(std::vector<Child>& children, double grace_seconds) {
  using clock = std::chrono::steady_clock;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::vector<std::string> failed;
  std::size_t causes = 0;  // leading entries of failed that caused the others
  bool stopping = false;
  clock::time_point deadline{};
  int signal_stage = 0;
  std::string culprit;     // named by the coupler before the launcher signalled anyone
  bool signalled = false;  // the launcher has sent a signal
  for (;;) {
    std::vector<pollfd> fds;
    for (auto& c : children)
      if (c.running) fds.push_back({c.output_fd, POLLIN, 0});
    if (fds.empty()) break;
    poll(fds.data(), fds.size(), 100);
    for (auto& c : children) {
      if (!c.running) continue;
      relay(c, false);
      if (culprit.empty() && !signalled && !interrupted && !c.fault_line.empty()) culprit = culprit_named_by(c.fault_line);
      if (reap(c) && c.exit_code != 0) {
        std::cout << "plexus: " << c.role << " exited with status " << c.exit_code << "\n";
        // A death by a signal the launcher did not send (a kill, a crash) is a cause; the
        // others exiting non-zero around it, even reaped before it, are the run stopping.
        if (c.exit_code > 128 && !c.signalled)
          failed.insert(failed.begin() + static_cast<std::ptrdiff_t>(causes++), c.role);
        else
          failed.push_back(c.role);
      }
    }
    if (interrupted && !stopping) {
      std::cout << "plexus: interrupted, stopping the run\n";
      failed.insert(failed.begin() + static_cast<std::ptrdiff_t>(causes++), "launcher (interrupted)");
      for (auto& c : children)
        if (c.running) {
          c.signalled = signalled = true;
          kill(c.pid, SIGTERM);
        }
    }
    if (!failed.empty() && !stopping) {
      stopping = true;
      // TERM waits until a stopped process continues: KILL it now, it is the one at fault.
      for (auto& c : children)
        if (c.running && c.stopped) {
          std::cout << "plexus: " << c.role << " is stopped and cannot exit by itself, sending KILL\n";
          failed.insert(failed.begin() + static_cast<std::ptrdiff_t>(causes++), c.role + " (stopped)");
          c.signalled = signalled = true;
          kill(c.pid, SIGKILL);
        }
      deadline = clock::now() + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(grace_seconds));
    }
    if (stopping && clock::now() > deadline && signal_stage < 2) {
      for (auto& c : children)
        if (c.running) {
          std::cout << "plexus: " << c.role << " did not exit in time, sending " << (signal_stage ? "KILL" : "TERM") << "\n";
          c.signalled = signalled = true;
          kill(c.pid, signal_stage ? SIGKILL : SIGTERM);
        }
      ++signal_stage;
      deadline = clock::now() + std::chrono::seconds(2);
    }
  }
  for (auto& c : children) {
    close(c.output_fd);
    if (c.log_fd >= 0) close(c.log_fd);
  }
  // The process named by the first ERROR or ABORT is the cause, whoever exited first: an entry
  // for that role ("membrane/0 (stopped)") moves to the front, or the role itself is put there.
  if (!culprit.empty() && !failed.empty()) {
    auto named = std::find_if(failed.begin(), failed.end(), [&](const std::string& f) {
      return f == culprit || f.starts_with(culprit + " (");
    });
    std::string entry = named != failed.end() ? *named : culprit;
    if (named != failed.end()) failed.erase(named);
    failed.insert(failed.begin(), entry);
  }
  return failed;
}

}  // namespace plexus::launcher

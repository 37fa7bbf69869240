// Child processes of the launcher: started with their output teed to a log file and to the
// terminal with a "[role]" prefix, watched together, stopped with TERM then KILL.
#pragma once
#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace plexus::launcher {

struct Child {
  std::string role;
  pid_t pid = -1;
  int output_fd = -1;   // read end of the child's stdout+stderr
  int log_fd = -1;      // role.log in the run directory
  std::string pending;  // partial line not yet printed
  bool running = false;
  bool stopped = false;  // stopped by a signal (SIGSTOP, SIGTSTP): it cannot exit by itself
  bool signalled = false;  // the launcher sent it TERM or KILL
  int exit_code = 0;     // exit status, or 128 + signal
  std::string fault_line;  // the coupler's first "coupler: run aborted: ..." line, as printed
};

// The role a coupler's fault line names: "coupler: run aborted: membrane/0 at step 3: ..." gives
// "membrane/0", "coupler: run aborted: fluid, membrane/0 at step 0: ..." gives "fluid"; "" for
// any other line. The coupler names the origin of the first ERROR or ABORT it saw, or the
// participant it lost (docs/protocol.md 6).
std::string culprit_named_by(const std::string& line);

// Starts argv[0] (an executable path) with the rest as arguments.
Child spawn(const std::string& role, const std::vector<std::string>& argv, const std::filesystem::path& log_file);

// Relays output and reaps children until all have exited. When one exits non-zero, the
// others get grace_seconds to exit by themselves (they are told by the coupler), then TERM,
// then KILL; a child that is stopped then is killed at once. Returns the roles that failed
// (empty: all exited 0), causes first: the process the coupler's fault line names (before the
// launcher signalled anyone), then a stopped child, one killed by a signal the launcher did not
// send, an interrupt; then the others in the order they exited.
std::vector<std::string> supervise(std::vector<Child>& children, double grace_seconds);

// Directory of the running executable (siblings plexus-fluid etc. live there or in ../fluid).
std::filesystem::path executable_dir();

}  // namespace plexus::launcher

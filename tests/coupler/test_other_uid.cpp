// Another local user against a run (issue 12; docs/protocol.md 4.1.1, 8.1): a process running
// as `nobody` tries to reach a live `plexus run` of a small coupled scene.
//  - On the default endpoint, the ipc:// socket in the run directory (created 0700), it can
//    neither read coupler.log (the session id) nor connect to the socket: connect(2) fails with
//    EACCES and ZeroMQ never gets an answer.
//  - On a tcp://127.0.0.1 endpoint it can connect and does: forged ABORTs naming membrane/0 with
//    guessed sessions (it cannot read the real one), ERROR, BYE, HELLOs as the scene's roles and
//    fuzzed messages (fuzz_messages.hpp); the coupler answers it with ERRORs.
// Either way the run ends with rc 0 and results bit for bit those of an undisturbed run.
// Needs root (to become nobody); skipped otherwise.
#include <gtest/gtest.h>

#include <grp.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <iostream>
#include <thread>

#include "fuzz_messages.hpp"
#include "fuzz_support.hpp"
#include "plexus/coupler/scene.hpp"
#include "plexus/protocol/messages.hpp"
#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using namespace std::chrono_literals;

namespace {

// 6 s at 2000 steps/s on an idle machine; the other user needs 1-2 s, and a new stranger is
// answered within 1.5 s after it (fuzz::answers_a_stranger).
constexpr int steps = 12000;

// What the other user found, one bit each; 0 is the expected outcome.
enum Found : int {
  read_the_log = 1,          // it could open coupler.log
  connected_ipc = 2,         // connect(2) to the run's ipc socket succeeded
  answered_over_ipc = 4,     // ZeroMQ over ipc got any answer
  not_heard_over_tcp = 8,    // over tcp no ERROR came back: it never reached the coupler
  failed = 16,               // an exception in the child
  not_nobody = 32,           // it could not become nobody
};

std::string found_text(int f) {
  std::string s;
  if (f & read_the_log) s += " it could read coupler.log;";
  if (f & connected_ipc) s += " connect(2) to the run's ipc socket succeeded;";
  if (f & answered_over_ipc) s += " it got an answer over ipc;";
  if (f & not_heard_over_tcp) s += " over tcp it got no ERROR (it never reached the coupler);";
  if (f & failed) s += " the child failed (see the test's output);";
  if (f & not_nobody) s += " it could not become nobody;";
  return s;
}

// Runs `body` in a forked child as nobody; its Found bits.
int as_nobody(const std::function<int()>& body) {
  const passwd* nobody = getpwnam("nobody");
  const pid_t pid = fork();
  if (pid == 0) {
    int code = 0;
    if (setgroups(0, nullptr) != 0 || setgid(nobody->pw_gid) != 0 || setuid(nobody->pw_uid) != 0 || geteuid() == 0) {
      _exit(not_nobody);
    }
    try {
      code = body();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "as nobody: %s\n", e.what());
      code = failed;
    }
    _exit(code);
  }
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (waitpid(pid, &status, WNOHANG) != pid) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return failed;
    }
    std::this_thread::sleep_for(20ms);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : failed;
}

bool can_read(const fs::path& file) {
  const int fd = open(file.c_str(), O_RDONLY);
  if (fd < 0) return false;
  close(fd);
  return true;
}

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t n = sizeof a;
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  close(fd);
  return ntohs(a.sin_port);
}

// A run of `scene` in `out`, started; returns once both participants joined.
std::unique_ptr<test::Child> start_run(const fs::path& scene, const fs::path& out, const fs::path& log) {
  auto child = std::make_unique<test::Child>(
      std::vector<std::string>{test::program("plexus").string(), "run", scene.string(), "--out", out.string()}, log);
  EXPECT_TRUE(fuzz::wait_for_text(out / "coupler.log", "membrane/0 joined", 60s)) << test::read_text(log);
  EXPECT_TRUE(fuzz::wait_for_text(out / "coupler.log", "fluid joined", 60s)) << test::read_text(log);
  return child;
}

void expect_undisturbed(test::Child& run, const fs::path& reference, const fs::path& out, const fs::path& log,
                        bool same_scene) {
  EXPECT_TRUE(!fuzz::wait_for_text(out / "coupler.log", "coupler: done:", 0ms))
      << "the run ended before the other user was done: raise `steps` (" << steps << ")";
  ASSERT_EQ(run.wait(180s), 0) << test::read_text(log);
  std::size_t compared = 0;
  const auto diffs = fuzz::compare_runs(reference, out, same_scene, &compared);
  EXPECT_TRUE(diffs.empty()) << diffs.size() << " differences, the first: " << diffs.front();
  EXPECT_GT(compared, 5u);
  EXPECT_EQ(fuzz::log_faults(out / "coupler.log"), "");
}

}  // namespace

// Can fail: a run started under umask 000 with --run-dir-mode 0755 has its socket srwxrwxrwx in a
// directory open to nobody, and nobody's connect(2) succeeds (seen this session by hand with
// setpriv --reuid=65534); coupler.log stays 0600 either way. The tcp part failed this session with
// "it never reached the coupler" while the run was too short to outlast it (2000 steps, 1 s).
TEST(OtherUid, CannotDisturbTheRun) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to run a process as another uid (nobody); running as uid " << geteuid();
  if (!getpwnam("nobody")) GTEST_SKIP() << "no user 'nobody' on this machine";
  const fs::path dir = test::fresh_directory("other-uid");
  fs::permissions(dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read |
                           fs::perms::others_exec);  // nobody may look inside; the run directories are 0700
  const fs::path scene = fuzz::small_coupled_scene(dir, steps, 1000, 2500);
  ASSERT_EQ(test::run({test::program("plexus").string(), "run", scene.string(), "--out", (dir / "alone").string()},
                      dir / "alone.log", 120s),
            0)
      << test::read_text(dir / "alone.log");

  // The default endpoint: the ipc socket in the run directory.
  {
    const fs::path out = dir / "ipc";
    auto run = start_run(scene, out, dir / "ipc.log");
    const fs::path socket_path = coupler::local_endpoint(fs::canonical(out)).substr(6);
    const int found = as_nobody([&] {
      int f = 0;
      if (can_read(out / "coupler.log")) f |= read_the_log;
      const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
      sockaddr_un a{};
      a.sun_family = AF_UNIX;
      std::strncpy(a.sun_path, socket_path.c_str(), sizeof a.sun_path - 1);
      if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) f |= connected_ipc;
      else std::fprintf(stderr, "as nobody: connect(%s): %s (as it should)\n", socket_path.c_str(), std::strerror(errno));
      close(fd);
      zmq::context_t ctx;
      zmq::socket_t s(ctx, zmq::socket_type::dealer);
      s.set(zmq::sockopt::routing_id, "membrane/0");
      s.set(zmq::sockopt::linger, 0);
      s.connect("ipc://" + socket_path.string());
      fuzz::send_frames(s, fuzz::stamped(protocol::make_abort({"membrane/0", "forged by nobody"}), 1, 0));
      fuzz::send_frames(s, fuzz::stamped(protocol::make_hello({"membrane/0", "nobody", {}}), 0, 1));
      if (fuzz::receive(s, false, 1500ms)) f |= answered_over_ipc;
      return f;
    });
    EXPECT_EQ(found, 0) << "as nobody against the ipc endpoint:" << found_text(found);
    expect_undisturbed(*run, dir / "alone", out, dir / "ipc.log", true);
  }

  // A tcp endpoint on the loopback: nobody connects and sends what it likes.
  {
    const int port = free_port();
    const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(port);
    const fs::path tcp_scene = fuzz::small_coupled_scene(dir / "tcp-scene", steps, 1000, 2500, endpoint);
    const fs::path out = dir / "tcp";
    auto run = start_run(tcp_scene, out, dir / "tcp.log");
    const int found = as_nobody([&] {
      int f = 0;
      if (can_read(out / "coupler.log")) f |= read_the_log;
      zmq::context_t ctx;
      fuzz::Generator gen(fuzz::settings_from_environment(20261217).seed + 7);
      // Forged ABORTs, ERRORs and BYEs with guessed sessions, over routing ids of the scene's
      // roles (the ROUTER drops a second connection of a connected id) and of its own.
      for (const std::string& id : std::vector<std::string>{"membrane/0", "fluid", "nobody", std::string("\x01\xfe\x7f", 3)}) {
        zmq::socket_t s(ctx, zmq::socket_type::dealer);
        s.set(zmq::sockopt::routing_id, id);
        s.set(zmq::sockopt::linger, 500);
        s.connect(endpoint);
        std::uint64_t seq = 0;
        for (const std::uint64_t guess : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{0x5e55}, gen.rng()()}) {
          fuzz::send_frames(s, fuzz::stamped(protocol::make_abort({"membrane/0", "forged by nobody"}), guess, seq++));
          fuzz::send_frames(s, fuzz::stamped(protocol::make_error({"membrane/0", "coupler", "bad_value", "STEP", "x",
                                                                  "y", "forged by nobody"}), guess, seq++));
          fuzz::send_frames(s, fuzz::stamped(protocol::make_bye("forged by nobody"), guess, seq++));
        }
        fuzz::send_frames(s, fuzz::stamped(protocol::make_hello({id, "nobody", {}}), 0, 0));
      }
      const auto injected = fuzz::inject_strangers(endpoint, "127.0.0.1:" + std::to_string(port), gen.rng()(), gen, 80);
      std::fprintf(stderr, "as nobody over tcp: %s\n", injected.summary().c_str());
      if (!fuzz::answers_a_stranger(endpoint, 10s)) f |= not_heard_over_tcp;
      return f;
    });
    EXPECT_EQ(found, 0) << "as nobody against " << endpoint << ":" << found_text(found);
    expect_undisturbed(*run, dir / "alone", out, dir / "tcp.log", false);
  }
  if (!HasFailure()) fs::remove_all(dir);
}

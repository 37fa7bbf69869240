#include "wire.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "plexus/protocol/messages.hpp"

namespace plexus::conform {

using clock_type = std::chrono::steady_clock;

void put_u16(RawFrames& f, std::size_t offset, std::uint16_t v) {
  for (std::size_t i = 0; i < 2; ++i) f.at(0).at(offset + i) = std::byte((v >> (8 * i)) & 0xff);
}
void put_u64(RawFrames& f, std::size_t offset, std::uint64_t v) {
  for (std::size_t i = 0; i < 8; ++i) f.at(0).at(offset + i) = std::byte((v >> (8 * i)) & 0xff);
}

RawPeer::RawPeer(zmq::socket_t socket, std::string peer, protocol::Channel channel, bool router)
    : socket_(std::move(socket)), peer_(std::move(peer)), channel_(channel), router_(router) {}

RawPeer RawPeer::dealer(zmq::context_t& context, const std::string& endpoint, const std::string& role,
                        const std::optional<transport::CurveClient>& curve) {
  zmq::socket_t s(context, zmq::socket_type::dealer);
  s.set(zmq::sockopt::routing_id, role);
  s.set(zmq::sockopt::linger, 0);
  if (curve) {
    s.set(zmq::sockopt::curve_serverkey, curve->server_public_key);
    s.set(zmq::sockopt::curve_publickey, curve->keys.public_key);
    s.set(zmq::sockopt::curve_secretkey, curve->keys.secret_key);
  }
  s.connect(endpoint);
  return RawPeer(std::move(s), "coupler", protocol::Channel(0), false);
}

RawPeer RawPeer::router(zmq::context_t& context, const std::string& endpoint, std::uint64_t session,
                        const std::string& participant, const std::optional<transport::CurveKeyPair>& curve) {
  zmq::socket_t s(context, zmq::socket_type::router);
  s.set(zmq::sockopt::linger, 0);
  if (curve) {
    s.set(zmq::sockopt::curve_server, true);
    s.set(zmq::sockopt::curve_secretkey, curve->secret_key);
  }
  s.set(zmq::sockopt::heartbeat_ivl, 1000);
  s.set(zmq::sockopt::heartbeat_timeout, 3000);
  s.bind(endpoint);
  return RawPeer(std::move(s), participant, protocol::Channel(session), true);
}

void RawPeer::send(const protocol::Message& m, const std::function<void(RawFrames&)>& mangle) {
  protocol::Message stamped = m;
  channel_.stamp(stamped.header);
  const protocol::Frames encoded = protocol::encode(stamped);
  RawFrames frames;
  for (std::size_t i = 0; i < encoded.count(); ++i) {
    const auto f = encoded.frame(i);
    frames.emplace_back(f.begin(), f.end());
  }
  if (mangle) mangle(frames);
  if (router_) socket_.send(zmq::buffer(peer_), zmq::send_flags::sndmore);
  for (std::size_t i = 0; i < frames.size(); ++i)
    socket_.send(zmq::buffer(frames[i].data(), frames[i].size()),
                 i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
}

std::optional<Incoming> RawPeer::receive(milliseconds timeout) {
  zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, timeout) <= 0) return std::nullopt;
  std::vector<zmq::message_t> parts;
  for (;;) {
    zmq::message_t part;
    (void)socket_.recv(part, zmq::recv_flags::none);
    const bool more = part.more();
    parts.push_back(std::move(part));
    if (!more) break;
  }
  Incoming in;
  std::size_t first = 0;
  if (router_) {
    in.from = parts.at(0).to_string();
    first = 1;
  } else {
    in.from = "coupler";
  }
  std::vector<std::span<const std::byte>> spans;
  for (std::size_t i = first; i < parts.size(); ++i)
    spans.emplace_back(static_cast<const std::byte*>(parts[i].data()), parts[i].size());
  try {
    protocol::Message m = protocol::decode(spans);
    channel_.check(m.header);
    in.message = std::move(m);
  } catch (const std::exception& e) {
    in.refusal = e.what();
  }
  return in;
}

protocol::Message RawPeer::expect(protocol::MessageType type, milliseconds timeout, const std::string& during) {
  const auto deadline = clock_type::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<milliseconds>(deadline - clock_type::now());
    if (left.count() <= 0)
      throw Fail("no " + std::string(protocol::name(type)) + " within " + std::to_string(timeout.count()) +
                 " ms " + during);
    auto in = receive(left);
    if (!in) continue;
    if (!in->message) throw Fail("refused a message " + during + ": " + in->refusal);
    const protocol::Message& m = *in->message;
    if (m.type() == type) return *in->message;
    if (m.type() == protocol::MessageType::error)
      throw Fail("got ERROR where " + std::string(protocol::name(type)) + " was due " + during + ": " +
                 protocol::read_error(m).reason);
    if (m.type() == protocol::MessageType::abort)
      throw Fail("got ABORT where " + std::string(protocol::name(type)) + " was due " + during + ": " +
                 protocol::read_abort(m).reason);
    throw Fail("got " + std::string(protocol::name(m.type())) + " where " + std::string(protocol::name(type)) +
               " was due " + during);
  }
}

Program::Program(const std::vector<std::string>& argv, const std::filesystem::path& log) : log_(log) {
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Fail("cannot write " + log.string() + ": " + std::strerror(errno));
  pid_ = ::fork();
  if (pid_ < 0) throw Fail(std::string("cannot fork: ") + std::strerror(errno));
  if (pid_ == 0) {
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    std::fprintf(stderr, "cannot execute %s: %s\n", args[0], std::strerror(errno));
    ::_exit(127);
  }
  ::close(fd);
}

Program::~Program() {
  if (!status_) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

std::optional<int> Program::wait(milliseconds timeout) {
  const auto deadline = clock_type::now() + timeout;
  while (!status_) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_)
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    else if (clock_type::now() >= deadline)
      break;
    else
      std::this_thread::sleep_for(milliseconds(20));
  }
  return status_;
}

std::string Program::output() const {
  std::ifstream in(log_);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

ForkedPeer::ForkedPeer(const std::function<void(const std::function<void()>& reached)>& body) {
  int fds[2];
  if (::pipe(fds) != 0) throw Fail(std::string("cannot create a pipe: ") + std::strerror(errno));
  pid_ = ::fork();
  if (pid_ < 0) throw Fail(std::string("cannot fork: ") + std::strerror(errno));
  if (pid_ == 0) {
    ::close(fds[0]);
    int code = 0;
    try {
      body([fd = fds[1]] { (void)!::write(fd, "r", 1); });
    } catch (const std::exception& e) {
      std::fprintf(stderr, "plexus-conform: the forked peer failed: %s\n", e.what());
      code = 1;
    }
    ::_exit(code);
  }
  ::close(fds[1]);
  pipe_fd_ = fds[0];
}

ForkedPeer::~ForkedPeer() {
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  ::close(pipe_fd_);
}

bool ForkedPeer::wait_reached(milliseconds timeout) {
  pollfd p{pipe_fd_, POLLIN, 0};
  char c;
  return ::poll(&p, 1, static_cast<int>(timeout.count())) == 1 && ::read(pipe_fd_, &c, 1) == 1;
}

void ForkedPeer::signal(int sig) { ::kill(pid_, sig); }

void expect_exit(Program& p, bool zero, milliseconds within, const std::string& what) {
  const auto status = p.wait(within);
  if (!status)
    throw Fail("the program still runs " + std::to_string(within.count() / 1000.0) + " s after " + what);
  if (zero && *status != 0) throw Fail("the program exited with status " + std::to_string(*status) + " after " + what);
  if (!zero && *status == 0) throw Fail("the program exited 0 after " + what + "; a fault must exit non-zero");
  if (!zero && *status > 128)
    throw Fail("the program was killed by signal " + std::to_string(*status - 128) + " after " + what +
               "; it must exit non-zero by itself, not crash");
}

void expect_output_names(const Program& p, const std::vector<std::string>& words) {
  const std::string out = p.output();
  for (const auto& w : words)
    if (out.find(w) == std::string::npos) {
      const std::string tail = out.size() > 400 ? out.substr(out.size() - 400) : out;
      throw Fail("its output does not name '" + w + "'; it ends with: " + tail);
    }
}

void expect_error_fault(RawPeer& peer, const std::string& fault, milliseconds within) {
  const protocol::Message m = peer.expect(protocol::MessageType::error, within, "after the faulty message");
  const protocol::ErrorReport e = protocol::read_error(m);
  if (e.fault != fault) throw Fail("ERROR names the fault '" + e.fault + "', expected '" + fault + "'");
  if (e.reason.empty()) throw Fail("ERROR has no reason");
}

protocol::ErrorReport expect_error_naming(RawPeer& peer, const std::string& fault, const std::vector<std::string>& words,
                                          milliseconds within) {
  const protocol::Message m = peer.expect(protocol::MessageType::error, within, "after the faulty message");
  const protocol::ErrorReport e = protocol::read_error(m);
  if (e.fault != fault)
    throw Fail("ERROR names the fault '" + e.fault + "', expected '" + fault + "' (reason: " + e.reason + ")");
  for (const auto& w : words)
    if (e.reason.find(w) == std::string::npos) throw Fail("the ERROR's reason does not name '" + w + "': " + e.reason);
  return e;
}

}  // namespace plexus::conform

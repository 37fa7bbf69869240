// compute_s (docs/protocol.md 4.2) counts from CONFIG: the coupler's wall clock starts after every
// CONFIG, so time a participant spends before it (restoring a checkpoint, reading a spin-up) must
// not count. It did, and a restarted run printed "fluid computes 116 % (waits -16 %)".
#include <gtest/gtest.h>

#include <future>
#include <thread>

#include <zmq.hpp>

#include "plexus/participant/participant.hpp"
#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"

using namespace plexus;
using namespace std::chrono_literals;

namespace {

std::vector<zmq::message_t> receive(zmq::socket_t& s) {
  zmq::pollitem_t item{s.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, 5000ms) != 1) return {};
  std::vector<zmq::message_t> parts;
  do {
    parts.emplace_back();
    (void)s.recv(parts.back());
  } while (parts.back().more());
  return parts;
}

protocol::Message decode(const std::vector<zmq::message_t>& parts) {
  std::vector<std::span<const std::byte>> frames;
  for (std::size_t i = 1; i < parts.size(); ++i)  // after the routing id
    frames.emplace_back(static_cast<const std::byte*>(parts[i].data()), parts[i].size());
  return protocol::decode(frames);
}

}  // namespace

// Watched failing with the reset of started_ and waiting_seconds_ in Participant::accept removed
// (compute_s then holds the 0.8 s of setup before CONFIG).
TEST(ComputeSeconds, CountFromConfigNotFromWelcome) {
  zmq::context_t ctx;
  zmq::socket_t coupler(ctx, zmq::socket_type::router);
  coupler.set(zmq::sockopt::linger, 0);
  coupler.bind("tcp://127.0.0.1:*");
  const std::string endpoint = coupler.get(zmq::sockopt::last_endpoint);
  std::promise<void> done;
  auto finished = done.get_future();
  auto participant = std::async(std::launch::async, [&] {
    participant::Options options;
    options.connect_timeout = 5000ms;
    participant::Participant p(endpoint, "fluid", options);
    std::this_thread::sleep_for(800ms);  // the setup before CONFIG, as a restore from a checkpoint
    p.accept({0, 1e-7, "test fluid"});
    p.send(protocol::make_step_done(1, 1e-7));
    finished.wait_for(10s);
  });
  auto hello = receive(coupler);
  ASSERT_FALSE(hello.empty()) << "no HELLO";
  protocol::Message w = protocol::make_welcome({42, "[fluid]\n", "SI", false});
  w.header.session = 42;
  const protocol::Frames welcome = protocol::encode(w);
  coupler.send(zmq::buffer(hello.front().data(), hello.front().size()), zmq::send_flags::sndmore);
  coupler.send(zmq::buffer(welcome.header.data(), welcome.header.size()), zmq::send_flags::sndmore);
  coupler.send(zmq::buffer(welcome.meta.data(), welcome.meta.size()), zmq::send_flags::none);
  const auto config = receive(coupler);
  ASSERT_FALSE(config.empty()) << "no CONFIG";
  EXPECT_EQ(decode(config).type(), protocol::MessageType::config);
  const auto step_done = receive(coupler);
  ASSERT_FALSE(step_done.empty()) << "no STEP_DONE";
  const protocol::Message m = decode(step_done);
  ASSERT_EQ(m.type(), protocol::MessageType::step_done);
  const auto compute = m.map.real("compute_s");
  ASSERT_TRUE(compute.has_value());
  EXPECT_GE(*compute, 0.0);
  EXPECT_LT(*compute, 0.4) << "compute_s counts the setup before CONFIG";
  done.set_value();
  participant.get();
}

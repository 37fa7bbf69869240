// A WELCOME of session 0 is refused by the participant library (docs/protocol.md 5): session 0
// would leave its session checks off. The coupler never sends it (StepLoop refuses session 0,
// test_strangers Session.ZeroIsRefused).
#include <gtest/gtest.h>

#include <future>

#include <zmq.hpp>

#include "plexus/participant/participant.hpp"
#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"

using namespace plexus;
using namespace std::chrono_literals;

// Watched failing (this session): with the `welcome_.session == 0` check of
// coupler/participant/src/participant.cpp removed (the participant accepts the WELCOME).
TEST(SessionZero, AWelcomeOfSessionZeroIsRefused) {
  zmq::context_t ctx;
  zmq::socket_t coupler(ctx, zmq::socket_type::router);
  coupler.set(zmq::sockopt::linger, 0);
  coupler.bind("tcp://127.0.0.1:*");
  const std::string endpoint = coupler.get(zmq::sockopt::last_endpoint);
  auto joined = std::async(std::launch::async, [&] {
    participant::Options options;
    options.connect_timeout = 5000ms;
    try {
      participant::Participant p(endpoint, "fluid", options);
      return std::string("accepted");
    } catch (const Error& e) {
      return std::string(e.what());
    }
  });
  zmq::pollitem_t item{coupler.handle(), 0, ZMQ_POLLIN, 0};
  ASSERT_EQ(zmq::poll(&item, 1, 5000ms), 1) << "no HELLO";
  std::vector<zmq::message_t> hello;
  do {
    hello.emplace_back();
    (void)coupler.recv(hello.back());
  } while (hello.back().more());
  const protocol::Frames welcome = protocol::encode(protocol::make_welcome({0, "[fluid]\n", "SI", false}));
  coupler.send(zmq::buffer(hello.front().data(), hello.front().size()), zmq::send_flags::sndmore);
  coupler.send(zmq::buffer(welcome.header.data(), welcome.header.size()), zmq::send_flags::sndmore);
  coupler.send(zmq::buffer(welcome.meta.data(), welcome.meta.size()), zmq::send_flags::none);
  ASSERT_EQ(joined.wait_for(10s), std::future_status::ready);
  const std::string outcome = joined.get();
  EXPECT_NE(outcome.find("session 0"), std::string::npos) << outcome;
}

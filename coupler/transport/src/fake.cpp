#include "plexus/transport/fake.hpp"

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>

#include "receive.hpp"

namespace plexus::transport {

struct FakeNetwork::State {
  struct Delivery {
    std::string from;
    std::vector<std::vector<std::byte>> frames;  // empty: the peer `from` was lost
    Connection connection = 0;
  };
  struct Box {
    bool alive = true;
    Connection connection = 0;  // a number of its own per endpoint made

    std::deque<Delivery> inbox;
    std::map<std::string, protocol::Channel> channels;  // per peer
    std::map<std::string, std::uint64_t> last_step;     // per peer, of messages received
  };
  std::mutex mutex;
  std::condition_variable arrived;
  std::uint64_t session;
  protocol::Limits limits;
  std::map<std::string, Box> boxes;
  Connection connections = 0;  // the last connection number given

  protocol::Channel& channel(const std::string& self, const std::string& peer) {
    return boxes[self].channels.try_emplace(peer, self == coupler_role ? session : 0).first->second;
  }
};

namespace {

class FakeEndpoint final : public Endpoint {
 public:
  FakeEndpoint(std::shared_ptr<FakeNetwork::State> state, std::string role)
      : state_(std::move(state)), role_(std::move(role)) {}

  ~FakeEndpoint() override {
    std::lock_guard lock(state_->mutex);
    state_->boxes[role_].alive = false;
    for (auto& [role, box] : state_->boxes) {
      if (box.alive && (role == coupler_role || role_ == coupler_role))
        box.inbox.push_back({role_, {}, state_->boxes[role_].connection});
    }
    state_->arrived.notify_all();
  }

  const std::string& role() const override { return role_; }

  void send(const std::string& to, const protocol::Message& message) override {
    std::lock_guard lock(state_->mutex);
    if (role_ != coupler_role && to != coupler_role) {
      throw plexus::Error(role_ + " cannot send to '" + to + "': participants talk only to the coupler",
                          "send to transport::coupler_role; the coupler routes data between participants");
    }
    auto target = state_->boxes.find(to);
    if (target == state_->boxes.end() || !target->second.alive) {
      throw plexus::Error("cannot send " + std::string(protocol::name(message.type())) + " to " + to +
                              ": no such peer is connected",
                          "create the endpoint for '" + to + "' before sending to it");
    }
    protocol::Header header = message.header;
    state_->channel(role_, to).stamp(header);
    const protocol::Frames encoded = protocol::encode({header, message.fields, message.map});
    State::Delivery delivery{role_, {}, state_->boxes[role_].connection};
    for (std::size_t i = 0; i < encoded.count(); ++i) {
      const auto f = encoded.frame(i);
      delivery.frames.emplace_back(f.begin(), f.end());
    }
    target->second.inbox.push_back(std::move(delivery));
    state_->arrived.notify_all();
  }

  std::optional<Event> poll(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(state_->mutex);
    auto& box = state_->boxes[role_];
    if (!state_->arrived.wait_for(lock, timeout, [&] { return !box.inbox.empty(); })) return std::nullopt;
    State::Delivery delivery = std::move(box.inbox.front());
    box.inbox.pop_front();
    if (delivery.frames.empty()) {
      PeerLost lost{delivery.from, std::nullopt, "disconnected", 0, {}};
      if (auto s = box.last_step.find(delivery.from); s != box.last_step.end()) lost.last_step = s->second;
      lost.connection = delivery.connection;
      // As over ZeroMQ: a new connection with that routing id starts a new conversation.
      box.channels.erase(delivery.from);
      box.last_step.erase(delivery.from);
      return lost;
    }
    std::vector<std::span<const std::byte>> frames(delivery.frames.begin(), delivery.frames.end());
    std::optional<std::uint64_t> step;
    Event event = detail::to_event(delivery.from, frames, state_->channel(role_, delivery.from), state_->limits, step);
    if (step) box.last_step[delivery.from] = *step;
    std::visit([&](auto& e) { e.connection = delivery.connection; }, event);
    return event;
  }

  // Arrays are copied in send(): nothing is ever borrowed past it.
  bool wait_released(std::chrono::milliseconds) override { return true; }

 private:
  using State = FakeNetwork::State;
  std::shared_ptr<State> state_;
  std::string role_;
};

}  // namespace

FakeNetwork::FakeNetwork(std::uint64_t session, protocol::Limits limits) : state_(std::make_shared<State>()) {
  state_->session = session;
  state_->limits = limits;
}

std::unique_ptr<Endpoint> FakeNetwork::endpoint(const std::string& role) {
  std::lock_guard lock(state_->mutex);
  auto [box, inserted] = state_->boxes.try_emplace(role);
  if (!inserted && box->second.alive) {
    throw plexus::Error("a fake endpoint for '" + role + "' already exists", "give every participant its own role");
  }
  box->second = State::Box{};
  box->second.connection = ++state_->connections;
  return std::make_unique<FakeEndpoint>(state_, role);
}

void FakeNetwork::inject(const std::string& from, const std::string& to, std::vector<std::vector<std::byte>> frames,
                         std::optional<Connection> connection) {
  std::lock_guard lock(state_->mutex);
  if (!connection) {
    auto sender = state_->boxes.find(from);
    connection = sender != state_->boxes.end() && sender->second.alive ? sender->second.connection
                                                                        : ++state_->connections;
  }
  state_->boxes[to].inbox.push_back({from, std::move(frames), *connection});
  state_->arrived.notify_all();
}

void FakeNetwork::inject_lost(const std::string& from, const std::string& to, Connection connection) {
  std::lock_guard lock(state_->mutex);
  state_->boxes[to].inbox.push_back({from, {}, connection});
  state_->arrived.notify_all();
}

Connection FakeNetwork::new_connection() {
  std::lock_guard lock(state_->mutex);
  return ++state_->connections;
}

}  // namespace plexus::transport

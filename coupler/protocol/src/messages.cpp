#include "plexus/protocol/messages.hpp"

#include <random>

namespace plexus::protocol {

namespace {

Message with_type(MessageType type) {
  Message m;
  m.header.type = type;
  return m;
}

[[noreturn]] void missing(const Message& m, std::string_view key, std::string_view kind) {
  throw DecodeError(DecodeFault::missing_key, std::string(name(m.type())),
                    std::string(kind) + " key '" + std::string(key) + "'",
                    m.map.has(key) ? "a value of another type" : "no such key");
}

std::string text(const Message& m, std::string_view key) {
  if (auto v = m.map.text(key)) return *v;
  missing(m, key, "text");
}

// Lists travel as text with one item per line (docs/protocol.md §3.3).
std::string join_lines(const std::vector<std::string>& items) {
  std::string s;
  for (const auto& item : items) s += (s.empty() ? "" : "\n") + item;
  return s;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> items;
  std::size_t start = 0;
  while (start < s.size()) {
    const std::size_t end = s.find('\n', start);
    items.push_back(s.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return items;
}

void require(const Message& m, std::initializer_list<MessageType> types) {
  for (MessageType t : types) {
    if (m.type() == t) return;
  }
  std::string expected;
  for (MessageType t : types) expected += (expected.empty() ? "" : " or ") + std::string(name(t));
  throw DecodeError(DecodeFault::unexpected_type, std::string(name(m.type())), expected, std::string(name(m.type())));
}

}  // namespace

std::uint64_t new_session_id() {
  std::random_device device;
  std::uint64_t id = 0;
  while (id == 0) id = (std::uint64_t{device()} << 32) ^ device();
  return id;
}

void expect(const Message& message, MessageType expected) { require(message, {expected}); }

Message make_hello(const Hello& hello) {
  Message m = with_type(MessageType::hello);
  m.map.set_text("role", hello.role);
  m.map.set_integer("protocol_major", version_major);
  m.map.set_integer("protocol_minor", version_minor);
  m.map.set_text("software_version", hello.software_version);
  m.map.set_text("capabilities", join_lines(hello.capabilities));
  return m;
}

Hello read_hello(const Message& m) {
  require(m, {MessageType::hello});
  return {text(m, "role"), text(m, "software_version"), split_lines(text(m, "capabilities"))};
}

Message make_welcome(const Welcome& welcome, std::vector<Field> attachments) {
  Message m = with_type(MessageType::welcome);
  m.header.session = welcome.session;
  m.map.set_text("config", welcome.config);
  m.map.set_text("units", welcome.units);
  if (welcome.streamed_steps) m.map.set_boolean("streamed_steps", true);
  if (welcome.exchange_interval != 1) m.map.set_integer("exchange_interval", welcome.exchange_interval);
  m.fields = std::move(attachments);
  return m;
}

Welcome read_welcome(const Message& m) {
  require(m, {MessageType::welcome});
  return {m.header.session, text(m, "config"), text(m, "units"), m.map.boolean("streamed_steps").value_or(false),
          m.map.integer("exchange_interval").value_or(1)};
}

Message make_config(const ConfigAccepted& config) {
  Message m = with_type(MessageType::config);
  m.map.set_integer("node_count", config.node_count);
  m.map.set_real("dt_max", config.dt_max);
  m.map.set_text("summary", config.summary);
  return m;
}

ConfigAccepted read_config(const Message& m) {
  require(m, {MessageType::config});
  return {m.map.integer("node_count").value_or(0), m.map.real("dt_max").value_or(0.0),
          m.map.text("summary").value_or("")};
}

Message make_step(std::uint64_t step, double time, double dt) {
  Message m = with_type(MessageType::step);
  m.header.step = step;
  m.header.time = time;
  m.header.dt = dt;
  return m;
}

Message make_step_done(std::uint64_t step, double time) {
  Message m = with_type(MessageType::step_done);
  m.header.step = step;
  m.header.time = time;
  return m;
}

Message make_positions_forces(std::uint64_t step, double time, double dt, std::span<const double> positions,
                              std::span<const double> forces, std::string origin) {
  if (positions.size() != forces.size()) {
    throw plexus::Error("POSITIONS_FORCES: " + std::to_string(positions.size()) + " position values but " +
                            std::to_string(forces.size()) + " force values",
                        "send one force vector per node position");
  }
  Message m = make_step(step, time, dt);
  m.header.type = MessageType::positions_forces;
  m.fields.push_back(Field::borrow("positions", "m", 3, positions));
  m.fields.push_back(Field::borrow("forces", "N", 3, forces));
  if (!origin.empty()) m.map.set_text("origin", std::move(origin));
  return m;
}

Message make_velocities(std::uint64_t step, double time, double dt, std::span<const double> velocities,
                        std::string origin) {
  Message m = make_step(step, time, dt);
  m.header.type = MessageType::velocities;
  m.fields.push_back(Field::borrow("velocities", "m/s", 3, velocities));
  if (!origin.empty()) m.map.set_text("origin", std::move(origin));
  return m;
}

Message forward_node_data(const Message& received, std::string origin, bool then_step) {
  require(received, {MessageType::positions_forces, MessageType::velocities});
  Message m;
  m.header = received.header;
  m.header.major = version_major;
  m.header.minor = version_minor;
  m.fields = received.fields;
  m.map.set_text("origin", std::move(origin));
  if (then_step) m.map.set_boolean("then_step", true);
  return m;
}

NodeData read_node_data(const Message& m) {
  require(m, {MessageType::positions_forces, MessageType::velocities});
  const std::string about(name(m.type()));
  auto vector_field = [&](std::string_view field_name, std::string_view unit) {
    const Field& f = m.field(field_name);
    const FieldDescriptor& d = f.descriptor();
    if (d.dtype != DType::f64 || d.components != 3 || d.unit != unit) {
      throw DecodeError(DecodeFault::field_mismatch, about + " field '" + d.name + "'",
                        "f64 x 3 in " + std::string(unit),
                        std::string(name(d.dtype)) + " x " + std::to_string(d.components) + " in '" + d.unit + "'");
    }
    return f.f64();
  };
  NodeData data;
  data.origin = m.map.text("origin").value_or("");
  data.then_step = m.map.boolean("then_step").value_or(false);
  if (m.type() == MessageType::positions_forces) {
    data.positions = vector_field("positions", "m");
    data.forces = vector_field("forces", "N");
    if (data.positions.size() != data.forces.size()) {
      throw DecodeError(DecodeFault::field_mismatch, about, "as many forces as positions",
                        std::to_string(data.forces.size() / 3) + " forces for " +
                            std::to_string(data.positions.size() / 3) + " positions");
    }
  } else {
    data.velocities = vector_field("velocities", "m/s");
  }
  return data;
}

namespace {
Message at_step(MessageType type, std::uint64_t step, double time) {
  Message m = with_type(type);
  m.header.step = step;
  m.header.time = time;
  return m;
}
}  // namespace

namespace {
// CHECKPOINT / OUTPUT: where to write; their *_DONE: the files written.
Message to_directory(MessageType type, std::uint64_t step, double time, std::string directory) {
  Message m = at_step(type, step, time);
  m.map.set_text("directory", std::move(directory));
  return m;
}
Message with_files(MessageType type, std::uint64_t step, const std::vector<std::string>& files) {
  Message m = at_step(type, step, 0.0);
  m.map.set_text("files", join_lines(files));
  return m;
}
}  // namespace

Message make_checkpoint(std::uint64_t step, double time, std::string directory) {
  return to_directory(MessageType::checkpoint, step, time, std::move(directory));
}
Message make_checkpoint_done(std::uint64_t step, std::vector<std::string> files) {
  return with_files(MessageType::checkpoint_done, step, files);
}
Message make_output(std::uint64_t step, double time, std::string directory) {
  return to_directory(MessageType::output, step, time, std::move(directory));
}
Message make_output_done(std::uint64_t step, std::vector<std::string> files) {
  return with_files(MessageType::output_done, step, files);
}

std::string read_directory(const Message& m) {
  require(m, {MessageType::checkpoint, MessageType::output});
  return text(m, "directory");
}

std::vector<std::string> read_files(const Message& m) {
  require(m, {MessageType::checkpoint_done, MessageType::output_done});
  return split_lines(text(m, "files"));
}

ErrorReport report(const DecodeError& error, std::string origin, std::string peer) {
  ErrorReport r;
  r.origin = std::move(origin);
  r.peer = std::move(peer);
  r.fault = std::string(name(error.fault()));
  r.message_type = error.about();
  r.expected = error.expected();
  r.got = error.got();
  r.reason = r.origin + " refused " + error.about() + " from " + r.peer + " (" + r.fault + "): expected " +
             r.expected + ", got " + r.got;
  return r;
}

Message make_error(const ErrorReport& r) {
  Message m = with_type(MessageType::error);
  m.map.set_text("origin", r.origin);
  m.map.set_text("peer", r.peer);
  m.map.set_text("fault", r.fault);
  m.map.set_text("message_type", r.message_type);
  m.map.set_text("expected", r.expected);
  m.map.set_text("got", r.got);
  m.map.set_text("reason", r.reason);
  return m;
}

Message make_error(const DecodeError& error, std::string origin, std::string peer) {
  return make_error(report(error, std::move(origin), std::move(peer)));
}

ErrorReport read_error(const Message& m) {
  require(m, {MessageType::error});
  return {text(m, "origin"),   text(m, "peer"), text(m, "fault"), text(m, "message_type"),
          text(m, "expected"), text(m, "got"),  text(m, "reason")};
}

Message make_abort(const Abort& abort) {
  Message m = with_type(MessageType::abort);
  m.map.set_text("origin", abort.origin);
  m.map.set_text("reason", abort.reason);
  return m;
}

Abort read_abort(const Message& m) {
  require(m, {MessageType::abort});
  return {text(m, "origin"), text(m, "reason")};
}

Message make_bye(std::string reason) {
  Message m = with_type(MessageType::bye);
  m.map.set_text("reason", std::move(reason));
  return m;
}

std::string read_bye(const Message& m) {
  require(m, {MessageType::bye});
  return m.map.text("reason").value_or("");
}

}  // namespace plexus::protocol

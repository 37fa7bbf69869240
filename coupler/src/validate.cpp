#include "plexus/coupler/validate.hpp"

#include <cmath>
#include <cstdio>

#include "plexus/coupler/step_loop.hpp"
#include "plexus/io/names.hpp"

namespace plexus::coupler {

namespace {

std::string number(double v) { return number_text(v); }

std::string step_of(const protocol::Message& m) {
  return std::string(protocol::name(m.type())) + " of step " + std::to_string(m.header.step);
}

constexpr const char* axes = "xyz";

}  // namespace

std::string number_text(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

std::string BadValue::where() const {
  std::string text = field;
  if (components > 1) {
    text += "[" + std::to_string(index) + "] (node " + std::to_string(index / components);
    text += components == 3 ? std::string(", ") + axes[index % 3] + ")" : ")";
  }
  return text + " = " + number(value);
}

std::optional<BadValue> first_bad_value(std::string_view field, std::span<const double> values, unsigned components,
                                        double bound, const std::string& bound_text) {
  const std::size_t c = std::max(1u, components);
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i])) return BadValue{std::string(field), i, components, values[i], "a finite number"};
  if (!std::isfinite(bound)) return std::nullopt;
  for (std::size_t i = 0; i + c <= values.size(); i += c) {
    double norm2 = 0;
    for (std::size_t a = 0; a < c; ++a) norm2 += values[i + a] * values[i + a];
    if (std::sqrt(norm2) > bound) {
      std::size_t largest = i;
      for (std::size_t a = 1; a < c; ++a)
        if (std::abs(values[i + a]) > std::abs(values[largest])) largest = i + a;
      return BadValue{std::string(field), largest, components, values[largest],
                      bound_text.empty() ? "a magnitude <= " + number(bound) : bound_text};
    }
  }
  return std::nullopt;
}

std::optional<BadValue> bad_time_step(std::string_view field, double dt) {
  if (std::isfinite(dt) && dt > 0 && std::isnormal(dt)) return std::nullopt;
  return BadValue{std::string(field), 0, 1, dt, "a finite, positive, normal time step [s]"};
}

std::optional<BadValue> bad_time(std::string_view field, double t) {
  if (std::isfinite(t)) return std::nullopt;
  return BadValue{std::string(field), 0, 1, t, "a finite time [s]"};
}

protocol::ErrorReport value_error(const BadValue& bad, const protocol::Message& refused, const std::string& refuser,
                                  const std::string& sender) {
  protocol::ErrorReport r;
  r.origin = refuser;
  r.peer = sender;
  r.fault = std::string(bad_value_fault);
  r.message_type = std::string(protocol::name(refused.type()));
  r.expected = bad.expected;
  r.got = bad.where();
  r.reason = refuser + " refused " + step_of(refused) + " from " + sender + " (bad_value): " + bad.where() +
             ", expected " + bad.expected;
  return r;
}

protocol::ErrorReport length_error(const protocol::Message& refused, const std::string& field, std::size_t announced,
                                   std::size_t got, const std::string& refuser, const std::string& sender) {
  protocol::ErrorReport r;
  r.origin = refuser;
  r.peer = sender;
  r.fault = "field_mismatch";
  r.message_type = std::string(protocol::name(refused.type()));
  r.expected = std::to_string(announced) + " nodes in '" + field + "'";
  r.got = std::to_string(got) + " nodes";
  r.reason = refuser + " refused " + step_of(refused) + " from " + sender + " (field_mismatch): '" + field +
             "' holds " + std::to_string(got) + " nodes, " + std::to_string(announced) + " were announced";
  return r;
}

void EntryChecks::refuse(const std::string& from, const protocol::Message& m, const protocol::ErrorReport& report,
                         const std::string& fix) {
  try {
    endpoint_.send(from, protocol::make_error(report));
  } catch (const std::exception&) {
    // the sender is gone; the RunFault below still names it
  }
  throw RunFault(from, m.header.step, "sent " + report.message_type + " that the coupler refused (" + report.fault +
                                          "): " + report.got + ", expected " + report.expected,
                 fix);
}

void EntryChecks::config(const std::string& role, const protocol::ConfigAccepted& c) {
  protocol::Message m;  // for the ERROR's wording: CONFIG of step 0
  m.header.type = protocol::MessageType::config;
  const bool membrane = role != "fluid";
  if (c.node_count < 0 || (membrane && c.node_count == 0))
    refuse(role, m,
           value_error({"node_count", 0, 1, static_cast<double>(c.node_count),
                        membrane ? "a positive number of nodes" : "0 or more nodes"},
                       m, "coupler", role),
           "report the number of membrane nodes the participant sends in POSITIONS_FORCES");
  if (c.dt_max != 0 || !membrane)
    if (auto bad = bad_time_step("dt_max", c.dt_max))
      refuse(role, m, value_error(*bad, m, "coupler", role),
             membrane ? "report the stability limit in s, or 0 for none"
                      : "the fluid reports its time step dt = (tau - 1/2)/3 dx^2/nu in s as dt_max");
  node_counts_[role] = c.node_count;
}

void EntryChecks::node_data(const std::string& from, const protocol::Message& m, const std::string& nodes_of, double t) {
  const std::string fix = "see the log of " + from + ": it computed a value that is not a number, or sent another "
                          "array than the one it announced in CONFIG (docs/protocol.md 6.1)";
  protocol::NodeData data;
  try {
    data = protocol::read_node_data(m);
  } catch (const protocol::DecodeError& e) {
    refuse(from, m, protocol::report(e, "coupler", from), fix);
  }
  if (auto bad = bad_time("time", m.header.time)) refuse(from, m, value_error(*bad, m, "coupler", from), fix);
  const double dt = m.header.dt;
  if (std::isfinite(dt) && dt > 0 && !(std::abs(m.header.time - t) <= 0.5 * dt))
    refuse(from, m, value_error({"time", 0, 1, m.header.time, "t_n = " + number(t) + " s"}, m, "coupler", from), fix);
  const auto announced = node_counts_.find(nodes_of);
  const std::size_t nodes = announced == node_counts_.end() ? 0 : static_cast<std::size_t>(announced->second);
  const bool pf = m.type() == protocol::MessageType::positions_forces;
  for (const auto& [name, values] : pf ? std::vector<std::pair<std::string, std::span<const double>>>{
                                             {"positions", data.positions}, {"forces", data.forces}}
                                       : std::vector<std::pair<std::string, std::span<const double>>>{
                                             {"velocities", data.velocities}}) {
    if (announced != node_counts_.end() && values.size() != 3 * nodes)
      refuse(from, m, length_error(m, name, nodes, values.size() / 3, "coupler", from), fix);
    if (auto bad = first_bad_value(name, values)) refuse(from, m, value_error(*bad, m, "coupler", from), fix);
  }
}

std::vector<std::string> EntryChecks::checkpoint_files(const std::string& from, const protocol::Message& done,
                                                       const std::filesystem::path& directory) {
  std::vector<std::string> files = protocol::read_files(done);
  for (const auto& f : files) {
    const bool plain = io::is_plain_file_name(f);
    if (plain && !std::filesystem::is_regular_file(directory / f)) {
      protocol::ErrorReport r{"coupler", from, std::string(bad_value_fault), "CHECKPOINT_DONE",
                              "files written into " + directory.string(), "the file name '" + f + "', no such file",
                              "coupler refused CHECKPOINT_DONE of step " + std::to_string(done.header.step) + " from " +
                                  from + ": it lists " + f + ", which is not in " + directory.string()};
      refuse(from, done, r, "write every checkpoint file into the CHECKPOINT's directory before CHECKPOINT_DONE");
    }
    if (!plain) {
      protocol::ErrorReport r;
      r.origin = "coupler";
      r.peer = from;
      r.fault = std::string(bad_value_fault);
      r.message_type = "CHECKPOINT_DONE";
      r.expected = "plain file names inside the checkpoint directory (docs/protocol.md 4.3)";
      r.got = "the file name '" + f.substr(0, 200) + "', which " + io::why_not_plain(f, false);
      r.reason = "coupler refused CHECKPOINT_DONE of step " + std::to_string(done.header.step) + " from " + from +
                 ": " + r.got;
      refuse(from, done, r, "list the checkpoint files by their names alone (fluid.h5), not by a path");
    }
  }
  return files;
}

}  // namespace plexus::coupler

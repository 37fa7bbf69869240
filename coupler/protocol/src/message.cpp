#include "plexus/protocol/message.hpp"

#include <algorithm>
#include <cstring>

namespace plexus::protocol {

std::string_view name(MessageType type) {
  switch (type) {
    case MessageType::hello: return "HELLO";
    case MessageType::welcome: return "WELCOME";
    case MessageType::config: return "CONFIG";
    case MessageType::step: return "STEP";
    case MessageType::positions_forces: return "POSITIONS_FORCES";
    case MessageType::velocities: return "VELOCITIES";
    case MessageType::step_done: return "STEP_DONE";
    case MessageType::checkpoint: return "CHECKPOINT";
    case MessageType::checkpoint_done: return "CHECKPOINT_DONE";
    case MessageType::output: return "OUTPUT";
    case MessageType::output_done: return "OUTPUT_DONE";
    case MessageType::error: return "ERROR";
    case MessageType::abort: return "ABORT";
    case MessageType::bye: return "BYE";
  }
  return "UNKNOWN";
}

std::size_t size_of(DType dtype) {
  switch (dtype) {
    case DType::f64: return 8;
    case DType::i64: return 8;
    case DType::u8: return 1;
  }
  return 0;
}

std::string_view name(DType dtype) {
  switch (dtype) {
    case DType::f64: return "f64";
    case DType::i64: return "i64";
    case DType::u8: return "u8";
  }
  return "unknown";
}

std::string_view name(DecodeFault fault) {
  switch (fault) {
    case DecodeFault::bad_magic: return "bad_magic";
    case DecodeFault::truncated: return "truncated";
    case DecodeFault::oversized: return "oversized";
    case DecodeFault::frame_count: return "frame_count";
    case DecodeFault::field_mismatch: return "field_mismatch";
    case DecodeFault::bad_map: return "bad_map";
    case DecodeFault::unknown_type: return "unknown_type";
    case DecodeFault::major_mismatch: return "major_mismatch";
    case DecodeFault::wrong_session: return "wrong_session";
    case DecodeFault::out_of_order: return "out_of_order";
    case DecodeFault::unexpected_type: return "unexpected_type";
    case DecodeFault::missing_field: return "missing_field";
    case DecodeFault::missing_key: return "missing_key";
  }
  return "unknown_fault";
}

namespace {

std::string fix_for(DecodeFault fault) {
  switch (fault) {
    case DecodeFault::bad_magic:
      return "only plexus participants may connect to the coupler's endpoint; check the endpoint address";
    case DecodeFault::truncated:
    case DecodeFault::frame_count:
    case DecodeFault::field_mismatch:
    case DecodeFault::bad_map:
      return "the sender's encoder does not follow docs/protocol.md §3; compare it with tests/protocol/golden";
    case DecodeFault::oversized:
      return "raise the coupling size limit or split the data; the limit guards against corrupt length fields";
    case DecodeFault::unknown_type:
      return "the sender uses a message type this build does not know; send only the types of the agreed minor version";
    case DecodeFault::major_mismatch:
      return "run the coupler and all participants from builds with the same protocol major version";
    case DecodeFault::wrong_session:
      return "a participant of another run is connected to this coupler; stop it or give each run its own endpoint";
    case DecodeFault::out_of_order:
      return "a message was lost or duplicated; restart the run from its last checkpoint";
    case DecodeFault::unexpected_type:
    case DecodeFault::missing_field:
    case DecodeFault::missing_key:
      return "the sender does not follow the exchange of docs/protocol.md §4-5";
  }
  return {};
}

// Text for a person made from wire bytes (a map key, a field name or unit): control characters and
// bytes that are not UTF-8 as \xHH, so that a refusal quoting them cannot start a line of its own in
// a log (a forged "coupler: run aborted: ..." for the launcher) or send invalid UTF-8 in an ERROR.
std::string printable(std::string_view s) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = c < 0x80 ? 1 : (c & 0xe0) == 0xc0 ? 2 : (c & 0xf0) == 0xe0 ? 3 : (c & 0xf8) == 0xf0 ? 4 : 0;
    bool utf8 = n > 1 && i + n <= s.size() && c >= 0xc2 && c <= 0xf4;
    for (std::size_t k = 1; utf8 && k < n; ++k) utf8 = (static_cast<unsigned char>(s[i + k]) & 0xc0) == 0x80;
    if (n == 1 && c >= 0x20 && c != 0x7f) {
      out += static_cast<char>(c);
    } else if (utf8) {
      out.append(s.substr(i, n));
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 0xf];
      n = 1;
    }
    i += n;
  }
  return out;
}

}  // namespace

DecodeError::DecodeError(DecodeFault fault, std::string about, std::string expected, std::string got)
    : plexus::Error(printable(about) + " refused (" + std::string(name(fault)) + "): expected " + printable(expected) +
                        ", got " + printable(got),
                    fix_for(fault)),
      fault_(fault),
      about_(printable(about)),
      expected_(printable(expected)),
      got_(printable(got)) {}

namespace {

void check_tuples(const std::string& field, std::size_t values, std::uint32_t components) {
  if (components == 0 || values % components != 0) {
    throw plexus::Error("field '" + field + "': " + std::to_string(values) +
                            " values are not a whole number of " + std::to_string(components) + "-tuples",
                        "pass interleaved tuples (x0 y0 z0 x1 y1 z1 ...) and a non-zero component count");
  }
}

}  // namespace

Field Field::borrow(std::string name, std::string unit, std::uint32_t components,
                    std::span<const double> values) {
  check_tuples(name, values.size(), components);
  Field f;
  f.descriptor_ = {std::move(name), DType::f64, components, values.size() / components, std::move(unit)};
  f.bytes_ = std::as_bytes(values);
  return f;
}

Field Field::borrow(std::string name, std::string unit, std::uint32_t components,
                    std::span<const std::int64_t> values) {
  check_tuples(name, values.size(), components);
  Field f;
  f.descriptor_ = {std::move(name), DType::i64, components, values.size() / components, std::move(unit)};
  f.bytes_ = std::as_bytes(values);
  return f;
}

Field Field::borrow_bytes(std::string name, std::span<const std::byte> bytes) {
  Field f;
  f.descriptor_ = {std::move(name), DType::u8, 1, bytes.size(), ""};
  f.bytes_ = bytes;
  return f;
}

Field Field::copy(FieldDescriptor descriptor, std::span<const std::byte> payload) {
  if (payload.size() != descriptor.payload_bytes()) {
    throw DecodeError(DecodeFault::field_mismatch, "field '" + descriptor.name + "'",
                      std::to_string(descriptor.payload_bytes()) + " bytes", std::to_string(payload.size()) + " bytes");
  }
  // double storage gives the 8-byte alignment that f64 and i64 views need.
  auto storage = std::make_shared<std::vector<double>>((payload.size() + 7) / 8);
  if (!payload.empty()) std::memcpy(storage->data(), payload.data(), payload.size());
  Field f;
  f.descriptor_ = std::move(descriptor);
  f.bytes_ = std::span<const std::byte>(reinterpret_cast<const std::byte*>(storage->data()), payload.size());
  f.owner_ = std::move(storage);
  return f;
}

Field Field::adopt(FieldDescriptor descriptor, std::span<const std::byte> payload, std::shared_ptr<const void> keep) {
  if (!keep || reinterpret_cast<std::uintptr_t>(payload.data()) % alignof(double) != 0 ||
      payload.size() != descriptor.payload_bytes())
    return copy(std::move(descriptor), payload);
  Field f;
  f.descriptor_ = std::move(descriptor);
  f.bytes_ = payload;
  f.owner_ = std::move(keep);
  return f;
}

std::span<const double> Field::f64() const {
  if (descriptor_.dtype != DType::f64) {
    throw DecodeError(DecodeFault::field_mismatch, "field '" + descriptor_.name + "'", "dtype f64",
                      "dtype " + std::string(protocol::name(descriptor_.dtype)));
  }
  return {reinterpret_cast<const double*>(bytes_.data()), bytes_.size() / 8};
}

std::span<const std::int64_t> Field::i64() const {
  if (descriptor_.dtype != DType::i64) {
    throw DecodeError(DecodeFault::field_mismatch, "field '" + descriptor_.name + "'", "dtype i64",
                      "dtype " + std::string(protocol::name(descriptor_.dtype)));
  }
  return {reinterpret_cast<const std::int64_t*>(bytes_.data()), bytes_.size() / 8};
}

void ControlMap::set(std::string key, Value value) {
  for (auto& [k, v] : entries_) {
    if (k == key) {
      v = std::move(value);
      return;
    }
  }
  entries_.emplace_back(std::move(key), std::move(value));
}

const Value* ControlMap::find(std::string_view key) const {
  auto it = std::find_if(entries_.begin(), entries_.end(), [&](const auto& e) { return e.first == key; });
  return it == entries_.end() ? nullptr : &it->second;
}

namespace {
template <class T>
std::optional<T> get(const ControlMap& map, std::string_view key) {
  const Value* v = map.find(key);
  if (v == nullptr || !std::holds_alternative<T>(*v)) return std::nullopt;
  return std::get<T>(*v);
}
}  // namespace

std::optional<std::int64_t> ControlMap::integer(std::string_view key) const { return get<std::int64_t>(*this, key); }
std::optional<double> ControlMap::real(std::string_view key) const { return get<double>(*this, key); }
std::optional<std::string> ControlMap::text(std::string_view key) const { return get<std::string>(*this, key); }
std::optional<std::vector<std::byte>> ControlMap::bytes(std::string_view key) const {
  return get<std::vector<std::byte>>(*this, key);
}
std::optional<bool> ControlMap::boolean(std::string_view key) const { return get<bool>(*this, key); }

const Field* Message::find_field(std::string_view field_name) const {
  for (const auto& f : fields) {
    if (f.name() == field_name) return &f;
  }
  return nullptr;
}

const Field& Message::field(std::string_view field_name) const {
  if (const Field* f = find_field(field_name)) return *f;
  std::string present;
  for (const auto& f : fields) present += (present.empty() ? "" : ", ") + f.name();
  throw DecodeError(DecodeFault::missing_field, std::string(name(type())), "field '" + std::string(field_name) + "'",
                    present.empty() ? "no fields" : "fields " + present);
}

}  // namespace plexus::protocol

// The plexus coupling message: header, field descriptors, arrays and a key/value map.
//
// Wire format, message types and the step sequence: docs/protocol.md. This header is the
// in-memory form; codec.hpp turns it into frames and back.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "plexus/common/error.hpp"

namespace plexus::protocol {

inline constexpr std::uint16_t version_major = 1;  // a different major is refused
inline constexpr std::uint16_t version_minor = 3;  // any minor of the same major is accepted

// Message types (docs/protocol.md §4). Codes are part of the wire format: never renumber.
enum class MessageType : std::uint16_t {
  hello = 1,             // participant -> coupler: role, versions, capabilities
  welcome = 2,           // coupler -> participant: session, scene config, units, attachments
  config = 3,            // participant -> coupler: config accepted, derived parameters
  step = 4,              // coupler -> participant: advance step n -> n+1 with dt
  positions_forces = 5,  // membrane -> coupler -> fluid: X_n [m], F_n [N]
  velocities = 6,        // fluid -> coupler -> membrane: u(X_n) [m/s]
  step_done = 7,         // participant -> coupler: reached step n+1
  checkpoint = 8,        // coupler -> participant: write state to a directory
  checkpoint_done = 9,   // participant -> coupler
  output = 10,           // coupler -> participant: write output for this step
  output_done = 11,      // participant -> coupler
  error = 12,            // either way: a message was refused
  abort = 13,            // either way: the run ends now, non-zero
  bye = 14,              // either way: orderly end
};
inline constexpr std::uint16_t max_message_type = 14;

// "HELLO", "POSITIONS_FORCES", ... as in docs/protocol.md.
std::string_view name(MessageType type);

// Element types of array frames; all little-endian.
enum class DType : std::uint8_t { f64 = 1, i64 = 2, u8 = 3 };
std::size_t size_of(DType dtype);
std::string_view name(DType dtype);

// Frame 0 (docs/protocol.md §3.1). session and sequence are stamped by the transport.
struct Header {
  std::uint16_t major = version_major;
  std::uint16_t minor = version_minor;
  MessageType type = MessageType::hello;
  std::uint16_t flags = 0;     // reserved: sent as 0, ignored on receipt
  std::uint64_t session = 0;   // 0 until the WELCOME assigns one
  std::uint64_t sequence = 0;  // per direction and peer, from 0, +1 per message
  std::uint64_t step = 0;      // the step n the message belongs to
  double time = 0;             // t_n [s]
  double dt = 0;               // [s]
};

// One entry of frame 1: what array frame 2+i holds.
struct FieldDescriptor {
  std::string name;             // "positions", "forces", "velocities", "geometry", ...
  DType dtype = DType::f64;
  std::uint32_t components = 1; // 3 for vectors, stored interleaved (x0 y0 z0 x1 ...)
  std::uint64_t count = 0;      // number of tuples (nodes)
  std::string unit;             // SI unit text: "m", "N", "m/s"; "" for pure numbers or bytes
  std::size_t payload_bytes() const { return size_of(dtype) * components * count; }
};

// An array with its descriptor. Either borrowed (points into caller memory; a transport
// sends it without copying, see transport/endpoint.hpp for the ownership rule) or owned
// (8-byte aligned storage kept alive by shared ownership, e.g. every received field).
class Field {
 public:
  // Borrow `values` as `components`-tuples; values.size() must be a multiple of components.
  static Field borrow(std::string name, std::string unit, std::uint32_t components,
                      std::span<const double> values);
  static Field borrow(std::string name, std::string unit, std::uint32_t components,
                      std::span<const std::int64_t> values);
  static Field borrow_bytes(std::string name, std::span<const std::byte> bytes);
  // Copy a payload (little-endian, any alignment) into owned aligned storage.
  static Field copy(FieldDescriptor descriptor, std::span<const std::byte> payload);
  // An owned field on a received payload in place: no copy when the payload is 8-byte aligned
  // (`keep` holds its memory, e.g. the transport's frames), a copy as above when it is not.
  static Field adopt(FieldDescriptor descriptor, std::span<const std::byte> payload, std::shared_ptr<const void> keep);

  const FieldDescriptor& descriptor() const { return descriptor_; }
  const std::string& name() const { return descriptor_.name; }
  std::span<const std::byte> bytes() const { return bytes_; }
  // Typed views; throw DecodeError(field_mismatch) if the dtype differs.
  std::span<const double> f64() const;
  std::span<const std::int64_t> i64() const;
  // Non-null for owned storage; a transport holds a copy until the frame is sent.
  const std::shared_ptr<const void>& owner() const { return owner_; }

 private:
  FieldDescriptor descriptor_;
  std::span<const std::byte> bytes_;
  std::shared_ptr<const void> owner_;
};

// Values of the control map (docs/protocol.md §3.3).
using Value = std::variant<std::int64_t, double, std::string, std::vector<std::byte>, bool>;

// Small self-describing key/value map, encoded in insertion order. Unknown keys are
// ignored by readers (a newer minor version may add keys).
class ControlMap {
 public:
  void set_integer(std::string key, std::int64_t value) { set(std::move(key), value); }
  void set_real(std::string key, double value) { set(std::move(key), value); }
  void set_text(std::string key, std::string value) { set(std::move(key), std::move(value)); }
  void set_bytes(std::string key, std::vector<std::byte> value) { set(std::move(key), std::move(value)); }
  void set_boolean(std::string key, bool value) { set(std::move(key), value); }
  void set(std::string key, Value value);  // replaces an existing key

  bool has(std::string_view key) const { return find(key) != nullptr; }
  const Value* find(std::string_view key) const;
  // Absent, or present with another type: nullopt.
  std::optional<std::int64_t> integer(std::string_view key) const;
  std::optional<double> real(std::string_view key) const;
  std::optional<std::string> text(std::string_view key) const;
  std::optional<std::vector<std::byte>> bytes(std::string_view key) const;
  std::optional<bool> boolean(std::string_view key) const;

  const std::vector<std::pair<std::string, Value>>& entries() const { return entries_; }
  friend bool operator==(const ControlMap&, const ControlMap&) = default;

 private:
  std::vector<std::pair<std::string, Value>> entries_;
};

struct Message {
  Header header;
  std::vector<Field> fields;
  ControlMap map;

  MessageType type() const { return header.type; }
  const Field* find_field(std::string_view name) const;
  // Throws DecodeError(missing_field) naming the message type and the field.
  const Field& field(std::string_view name) const;
};

// Why a message was refused (docs/protocol.md §6). The names are sent in ERROR.fault.
enum class DecodeFault {
  bad_magic,        // not a plexus message (foreign bytes)
  truncated,        // a frame ends before its content
  oversized,        // a frame or count beyond the configured limit
  frame_count,      // number of frames differs from 2 + field count
  field_mismatch,   // array frame length or dtype differs from its descriptor
  bad_map,          // malformed key/value entry or trailing bytes
  unknown_type,     // message type code not defined in this major version
  major_mismatch,   // protocol major version differs
  wrong_session,    // session id differs from the one assigned in WELCOME
  out_of_order,     // sequence number is not the next expected one
  unexpected_type,  // a valid message at the wrong point of the exchange
  missing_field,    // a required array is absent
  missing_key,      // a required map key is absent or has another type
};
std::string_view name(DecodeFault fault);

// A typed refusal. The caller turns it into an ERROR message (messages.hpp: make_error).
class DecodeError : public plexus::Error {
 public:
  DecodeError(DecodeFault fault, std::string about, std::string expected, std::string got);
  DecodeFault fault() const { return fault_; }
  const std::string& about() const { return about_; }  // the message type concerned, or "message"
  const std::string& expected() const { return expected_; }
  const std::string& got() const { return got_; }

 private:
  DecodeFault fault_;
  std::string about_, expected_, got_;
};

}  // namespace plexus::protocol

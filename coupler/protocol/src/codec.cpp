#include "plexus/protocol/codec.hpp"

#include <bit>
#include <cstring>
#include <limits>

namespace plexus::protocol {

// Array frames are the host's float64/int64 memory, sent as they are (no copy): the wire is
// little-endian, so this implementation only builds on little-endian hosts. Header and map
// fields are written byte by byte and do not depend on this.
static_assert(std::endian::native == std::endian::little,
              "plexus array frames are raw little-endian: port encode()/decode() with byte swaps first");
static_assert(std::numeric_limits<double>::is_iec559, "the wire carries IEEE 754 binary64");

namespace {

enum class ValueTag : std::uint8_t { integer = 1, real = 2, text = 3, bytes = 4, boolean = 5 };

class Writer {
 public:
  explicit Writer(std::vector<std::byte>& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(std::byte{v}); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void raw(std::span<const std::byte> b) { out_.insert(out_.end(), b.begin(), b.end()); }
  void str16(const std::string& s, const std::string& what) {
    if (s.size() > 0xffff) {
      throw plexus::Error(what + " '" + s.substr(0, 40) + "...' is longer than 65535 bytes",
                          "use short names; put long text in a text value of the map");
    }
    u16(static_cast<std::uint16_t>(s.size()));
    raw(std::as_bytes(std::span(s.data(), s.size())));
  }
  void blob32(std::span<const std::byte> b) {
    if (b.size() > 0xffffffffu) {
      throw plexus::Error("a map value of " + std::to_string(b.size()) + " bytes exceeds 4 GiB",
                          "send large data as a u8 field instead of a map value");
    }
    u32(static_cast<std::uint32_t>(b.size()));
    raw(b);
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(std::byte(static_cast<std::uint8_t>(v >> (8 * i))));
  }
  std::vector<std::byte>& out_;
};

class Reader {
 public:
  Reader(std::span<const std::byte> in, std::string about) : in_(in), about_(std::move(about)) {}
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  double f64() { return std::bit_cast<double>(u64()); }
  std::span<const std::byte> raw(std::size_t n, const char* what) {
    need(n, what);
    auto s = in_.subspan(pos_, n);
    pos_ += n;
    return s;
  }
  std::string str(std::size_t n, const char* what) {
    auto s = raw(n, what);
    return {reinterpret_cast<const char*>(s.data()), s.size()};
  }
  std::size_t left() const { return in_.size() - pos_; }

 private:
  void need(std::size_t n, const char* what) {
    if (left() < n) {
      throw DecodeError(DecodeFault::truncated, about_, std::to_string(n) + " more bytes for " + what,
                        std::to_string(left()) + " bytes left at offset " + std::to_string(pos_));
    }
  }
  std::uint64_t le(int n) {
    need(static_cast<std::size_t>(n), "a number");
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= std::uint64_t(std::to_integer<std::uint8_t>(in_[pos_ + i])) << (8 * i);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  std::span<const std::byte> in_;
  std::size_t pos_ = 0;
  std::string about_;
};

void write_map(Writer& w, const ControlMap& map) {
  w.u32(static_cast<std::uint32_t>(map.entries().size()));
  for (const auto& [key, value] : map.entries()) {
    w.str16(key, "map key");
    std::visit(
        [&](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::int64_t>) {
            w.u8(std::uint8_t(ValueTag::integer));
            w.u64(static_cast<std::uint64_t>(v));
          } else if constexpr (std::is_same_v<T, double>) {
            w.u8(std::uint8_t(ValueTag::real));
            w.f64(v);
          } else if constexpr (std::is_same_v<T, std::string>) {
            w.u8(std::uint8_t(ValueTag::text));
            w.blob32(std::as_bytes(std::span(v.data(), v.size())));
          } else if constexpr (std::is_same_v<T, std::vector<std::byte>>) {
            w.u8(std::uint8_t(ValueTag::bytes));
            w.blob32(v);
          } else {
            w.u8(std::uint8_t(ValueTag::boolean));
            w.u8(v ? 1 : 0);
          }
        },
        value);
  }
}

ControlMap read_map(Reader& r, const std::string& about, const Limits& limits) {
  ControlMap map;
  const std::uint32_t n = r.u32();
  if (n > limits.max_map_entries) {
    throw DecodeError(DecodeFault::oversized, about, "at most " + std::to_string(limits.max_map_entries) + " map entries",
                      std::to_string(n) + " entries");
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    std::string key = r.str(r.u16(), "a map key");
    const std::uint8_t tag = r.u8();
    switch (static_cast<ValueTag>(tag)) {
      case ValueTag::integer: map.set_integer(key, static_cast<std::int64_t>(r.u64())); break;
      case ValueTag::real: map.set_real(key, r.f64()); break;
      case ValueTag::text: map.set_text(key, r.str(r.u32(), "a text value")); break;
      case ValueTag::bytes: {
        auto b = r.raw(r.u32(), "a bytes value");
        map.set_bytes(key, {b.begin(), b.end()});
        break;
      }
      case ValueTag::boolean: {
        const std::uint8_t b = r.u8();
        if (b > 1) throw DecodeError(DecodeFault::bad_map, about, "boolean 0 or 1 for key '" + key + "'", std::to_string(b));
        map.set_boolean(key, b == 1);
        break;
      }
      default:
        throw DecodeError(DecodeFault::bad_map, about, "value type 1-5 for key '" + key + "'",
                          "value type " + std::to_string(tag));
    }
  }
  return map;
}

}  // namespace

std::span<const std::byte> Frames::frame(std::size_t i) const {
  if (i == 0) return header;
  if (i == 1) return meta;
  return arrays.at(i - 2);
}

Frames encode(const Message& message) {
  Frames out;
  const Header& h = message.header;
  Writer w(out.header);
  for (std::uint8_t m : magic) w.u8(m);
  w.u16(h.major);
  w.u16(h.minor);
  w.u16(static_cast<std::uint16_t>(h.type));
  w.u16(h.flags);
  w.u32(static_cast<std::uint32_t>(message.fields.size()));
  w.u64(h.session);
  w.u64(h.sequence);
  w.u64(h.step);
  w.f64(h.time);
  w.f64(h.dt);

  Writer m(out.meta);
  for (const Field& f : message.fields) {
    const FieldDescriptor& d = f.descriptor();
    m.str16(d.name, "field name");
    m.u8(static_cast<std::uint8_t>(d.dtype));
    m.u32(d.components);
    m.u64(d.count);
    m.str16(d.unit, "unit");
    out.arrays.push_back(f.bytes());
  }
  write_map(m, message.map);
  return out;
}

Header decode_header(std::span<const std::byte> frame0) {
  const bool magic_ok = [&] {
    for (std::size_t i = 0; i < 4 && i < frame0.size(); ++i) {
      if (std::to_integer<std::uint8_t>(frame0[i]) != magic[i]) return false;
    }
    return true;
  }();
  if (!magic_ok) {
    throw DecodeError(DecodeFault::bad_magic, "message", "magic 'PLXS' (50 4c 58 53)", "foreign bytes");
  }
  if (frame0.size() != header_bytes) {
    throw DecodeError(frame0.size() < header_bytes ? DecodeFault::truncated : DecodeFault::oversized,
                      "message header", std::to_string(header_bytes) + " bytes",
                      std::to_string(frame0.size()) + " bytes");
  }
  Reader r(frame0, "message header");
  r.raw(4, "magic");
  Header h;
  h.major = r.u16();
  h.minor = r.u16();
  if (h.major != version_major) {
    throw DecodeError(DecodeFault::major_mismatch, "message", "protocol " + std::to_string(version_major) + ".x (this build speaks " +
                          std::to_string(version_major) + "." + std::to_string(version_minor) + ")",
                      "protocol " + std::to_string(h.major) + "." + std::to_string(h.minor));
  }
  const std::uint16_t type = r.u16();
  if (type == 0 || type > max_message_type) {
    throw DecodeError(DecodeFault::unknown_type, "type " + std::to_string(type),
                      "a message type 1-" + std::to_string(max_message_type) + " of protocol " +
                          std::to_string(version_major) + "." + std::to_string(version_minor),
                      "unknown message type " + std::to_string(type));
  }
  h.type = static_cast<MessageType>(type);
  h.flags = r.u16();
  r.u32();  // field count, checked by decode()
  h.session = r.u64();
  h.sequence = r.u64();
  h.step = r.u64();
  h.time = r.f64();
  h.dt = r.f64();
  return h;
}

Message decode(std::span<const std::span<const std::byte>> frames, const Limits& limits,
               std::shared_ptr<const void> keep) {
  if (frames.empty()) throw DecodeError(DecodeFault::frame_count, "message", "at least 2 frames", "0 frames");
  Message msg;
  msg.header = decode_header(frames[0]);
  const std::string about(name(msg.header.type));

  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].size() > limits.max_frame_bytes) {
      throw DecodeError(DecodeFault::oversized, about, "frames of at most " + std::to_string(limits.max_frame_bytes) + " bytes",
                        "frame " + std::to_string(i) + " of " + std::to_string(frames[i].size()) + " bytes");
    }
  }
  std::uint32_t field_count = 0;
  for (int i = 0; i < 4; ++i) field_count |= std::uint32_t(std::to_integer<std::uint8_t>(frames[0][12 + i])) << (8 * i);
  if (field_count > limits.max_fields) {
    throw DecodeError(DecodeFault::oversized, about, "at most " + std::to_string(limits.max_fields) + " fields",
                      std::to_string(field_count) + " fields");
  }
  if (frames.size() != 2 + std::size_t{field_count}) {
    throw DecodeError(DecodeFault::frame_count, about, std::to_string(2 + field_count) + " frames (header, descriptors, " +
                          std::to_string(field_count) + " arrays)",
                      std::to_string(frames.size()) + " frames");
  }

  Reader r(frames[1], about + " descriptors");
  std::vector<FieldDescriptor> descriptors;
  for (std::uint32_t i = 0; i < field_count; ++i) {
    FieldDescriptor d;
    d.name = r.str(r.u16(), "a field name");
    const std::uint8_t dtype = r.u8();
    if (dtype < 1 || dtype > 3) {
      throw DecodeError(DecodeFault::field_mismatch, about + " field '" + d.name + "'", "dtype 1 (f64), 2 (i64) or 3 (u8)",
                        "dtype " + std::to_string(dtype));
    }
    d.dtype = static_cast<DType>(dtype);
    d.components = r.u32();
    d.count = r.u64();
    d.unit = r.str(r.u16(), "a unit");
    const std::uint64_t tuple_bytes = size_of(d.dtype) * std::uint64_t{d.components};
    if (d.components == 0 || d.count > limits.max_frame_bytes / tuple_bytes) {
      throw DecodeError(DecodeFault::oversized, about + " field '" + d.name + "'",
                        "components >= 1 and at most " + std::to_string(limits.max_frame_bytes) + " bytes",
                        std::to_string(d.components) + " x " + std::to_string(d.count) + " of " +
                            std::string(name(d.dtype)));
    }
    descriptors.push_back(std::move(d));
  }
  msg.map = read_map(r, about + " map", limits);
  if (r.left() != 0) {
    throw DecodeError(DecodeFault::bad_map, about + " descriptors", "end of frame 1 after the map",
                      std::to_string(r.left()) + " trailing bytes");
  }
  for (std::uint32_t i = 0; i < field_count; ++i) {
    const auto payload = frames[2 + i];
    if (payload.size() != descriptors[i].payload_bytes()) {
      throw DecodeError(DecodeFault::field_mismatch, about + " field '" + descriptors[i].name + "'",
                        std::to_string(descriptors[i].payload_bytes()) + " bytes (" +
                            std::to_string(descriptors[i].components) + " x " + std::to_string(descriptors[i].count) +
                            " " + std::string(name(descriptors[i].dtype)) + ")",
                        std::to_string(payload.size()) + " bytes in frame " + std::to_string(2 + i));
    }
    msg.fields.push_back(Field::adopt(std::move(descriptors[i]), payload, keep));
  }
  return msg;
}

void Channel::stamp(Header& header) {
  header.session = session_;
  header.sequence = next_out_++;
}

void Channel::check(const Header& header) {
  const std::string about(name(header.type));
  if (session_ != 0) {
    const std::uint64_t expected = header.type == MessageType::hello ? 0 : session_;
    if (header.session != expected) {
      throw DecodeError(DecodeFault::wrong_session, about, "session " + std::to_string(expected),
                        "session " + std::to_string(header.session));
    }
  } else if (header.type == MessageType::welcome) {
    session_ = header.session;
  }
  if (header.sequence != next_in_) {
    const std::uint64_t expected = next_in_;
    next_in_ = header.sequence + 1;
    throw DecodeError(DecodeFault::out_of_order, about, "sequence number " + std::to_string(expected),
                      "sequence number " + std::to_string(header.sequence));
  }
  ++next_in_;
}

}  // namespace plexus::protocol

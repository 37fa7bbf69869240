#include "fuzz_messages.hpp"

#include <array>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <span>

#include "../../coupler/protocol/tools/golden_examples.hpp"
#include "plexus/protocol/messages.hpp"

namespace plexus::fuzz {

namespace {

// Offsets of the header fields (docs/protocol.md 3.1).
constexpr std::size_t major_at = 4, minor_at = 6, type_at = 8, flags_at = 10, field_count_at = 12, session_at = 16,
                      sequence_at = 24, step_at = 32, time_at = 40, dt_at = 48;
constexpr std::size_t header_boundaries[] = {0, 2, 4, 6, 8, 10, 12, 16, 24, 32, 40, 48, 55};

void put(std::vector<std::byte>& f, std::size_t at, std::uint64_t v, int bytes) {
  if (f.size() < at + static_cast<std::size_t>(bytes)) f.resize(at + static_cast<std::size_t>(bytes));
  for (int i = 0; i < bytes; ++i) f[at + static_cast<std::size_t>(i)] = std::byte((v >> (8 * i)) & 0xff);
}
std::uint64_t get(const std::vector<std::byte>& f, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes && at + static_cast<std::size_t>(i) < f.size(); ++i)
    v |= std::uint64_t(std::to_integer<std::uint8_t>(f[at + static_cast<std::size_t>(i)])) << (8 * i);
  return v;
}
void append(std::vector<std::byte>& f, std::uint64_t v, int bytes) { put(f, f.size(), v, bytes); }
void append(std::vector<std::byte>& f, std::string_view s) {
  for (char c : s) f.push_back(std::byte(static_cast<unsigned char>(c)));
}

// Where the parts of frame 1 start: each descriptor's dtype, components, count and unit length,
// and the map (the message's own encoding, so the offsets are those of the frames).
struct Layout {
  struct Descriptor {
    std::size_t name_length, dtype, components, count, unit_length;
  };
  std::vector<Descriptor> descriptors;
  std::size_t map = 0;
  std::vector<std::size_t> text_lengths;  // the u32 length of each text or bytes value
};
Layout layout_of(const protocol::Message& m) {
  Layout l;
  std::size_t at = 0;
  for (const auto& f : m.fields) {
    const auto& d = f.descriptor();
    Layout::Descriptor p;
    p.name_length = at;
    at += 2 + d.name.size();
    p.dtype = at;
    p.components = at + 1;
    p.count = at + 5;
    p.unit_length = at + 13;
    at += 13 + 2 + d.unit.size();
    l.descriptors.push_back(p);
  }
  l.map = at;
  at += 4;
  for (const auto& [key, value] : m.map.entries()) {
    at += 2 + key.size() + 1;
    if (std::holds_alternative<std::string>(value) || std::holds_alternative<std::vector<std::byte>>(value)) {
      l.text_lengths.push_back(at);
      at += 4 + (std::holds_alternative<std::string>(value) ? std::get<std::string>(value).size()
                                                              : std::get<std::vector<std::byte>>(value).size());
    } else {
      at += std::holds_alternative<bool>(value) ? 1 : 8;
    }
  }
  return l;
}

const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                           -std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(),
                           1e300,
                           -1e300,
                           -1.0,
                           5e-324,
                           -0.0,
                           0.0,
                           std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::min()};

// Map keys the programs read, and a few they do not. Not `directory` or `run_directory`: a
// participant writes where they point, and random text there would write outside the test's
// scratch directory (what an OUTPUT may name is the coupler's business, docs/protocol.md 4.3).
const char* const keys[] = {"role",   "protocol_major", "protocol_minor", "software_version", "capabilities",
                            "config", "units",          "restart",        "streamed_steps",   "node_count",
                            "dt_max", "summary",        "origin",         "then_step",        "files",
                            "fault",  "reason",         "peer",           "message_type",     "expected",
                            "got",    "compute_s",      "",               "x-unknown"};

std::string random_text(std::mt19937_64& rng, std::size_t max) {
  static const std::string_view words[] = {"fluid",  "membrane/0", "coupler", "membrane/1", "../../etc/passwd",
                                           "/tmp/x", "[fluid2]",   "SI",      "\n",         "checkpoint\noutput"};
  std::string s;
  if (rng() % 2) {
    s = words[rng() % std::size(words)];
  } else {
    const std::size_t n = rng() % (max + 1);
    for (std::size_t i = 0; i < n; ++i) s += static_cast<char>(rng() % 256);
  }
  return s;
}

void append_entry(std::vector<std::byte>& f, std::mt19937_64& rng) {
  const std::string key = rng() % 5 ? keys[rng() % std::size(keys)] : random_text(rng, 12);
  append(f, key.size(), 2);
  append(f, key);
  const unsigned tag = rng() % 8 ? 1 + rng() % 5 : static_cast<unsigned>(std::array{0, 6, 7, 255}[rng() % 4]);
  append(f, tag, 1);
  switch (tag) {
    case 1: append(f, rng() % 3 ? rng() % 4 : rng(), 8); break;  // integers: small, or any (negative)
    case 2: append(f, std::bit_cast<std::uint64_t>(specials[rng() % std::size(specials)]), 8); break;
    case 3:
    case 4: {
      const std::string v = random_text(rng, 40);
      append(f, v.size(), 4);
      append(f, v);
      break;
    }
    case 5: append(f, std::array{0u, 1u, 2u, 255u}[rng() % 4], 1); break;
    default: append(f, rng(), 8); break;  // an unknown tag: whatever follows
  }
}

}  // namespace

std::string_view name(Family family) {
  switch (family) {
    case Family::bit_flip: return "bit_flip";
    case Family::truncation: return "truncation";
    case Family::frame_count: return "frame_count";
    case Family::huge_length: return "huge_length";
    case Family::dtype_unit: return "dtype_unit";
    case Family::unknown_type: return "unknown_type";
    case Family::session_sequence: return "session_sequence";
    case Family::bad_number: return "bad_number";
    case Family::random_map: return "random_map";
    case Family::foreign_bytes: return "foreign_bytes";
    case Family::version: return "version";
    case Family::map_flood: return "map_flood";
  }
  return "?";
}

Frames frames_of(const protocol::Message& message) {
  const protocol::Frames encoded = protocol::encode(message);
  Frames out;
  for (std::size_t i = 0; i < encoded.count(); ++i) {
    const auto f = encoded.frame(i);
    out.emplace_back(f.begin(), f.end());
  }
  return out;
}

Frames stamped(protocol::Message m, std::uint64_t session, std::uint64_t sequence) {
  m.header.session = session;
  m.header.sequence = sequence;
  return frames_of(m);
}

Settings settings_from_environment(std::uint64_t default_seed) {
  Settings s{default_seed, 1.0};
  if (const char* seed = std::getenv("PLEXUS_FUZZ_SEED"); seed && *seed) s.seed = std::strtoull(seed, nullptr, 0);
  if (const char* cases = std::getenv("PLEXUS_FUZZ_CASES"); cases && *cases)
    s.scale = std::strtod(cases, nullptr) / static_cast<double>(default_total_cases);
  return s;
}

std::size_t scaled(std::size_t cases, const Settings& s) {
  const double n = static_cast<double>(cases) * s.scale;
  return n < 1 ? 1 : static_cast<std::size_t>(n + 0.5);
}

std::vector<protocol::Message> golden_bases(std::uint64_t session) {
  std::vector<protocol::Message> out;
  for (auto& e : protocol::golden::examples()) {
    protocol::Message m = e.message;
    // Owned copies of the borrowed arrays: the examples' arrays are static, the copies outlive any use.
    for (auto& f : m.fields) f = protocol::Field::copy(f.descriptor(), f.bytes());
    if (m.type() != protocol::MessageType::hello) m.header.session = session;
    out.push_back(std::move(m));
  }
  return out;
}

Case Generator::next(const std::vector<protocol::Message>& bases) {
  const auto family = static_cast<Family>(turn_++ % family_count);
  return mutate(bases.at(below(bases.size())), family);
}

Case Generator::mutate(const protocol::Message& base, Family family) {
  Case c{family, std::string(protocol::name(base.type())), "", frames_of(base)};
  Frames& f = c.frames;
  auto& rng = rng_;
  const Layout layout = layout_of(base);
  auto any_frame = [&]() -> std::size_t { return rng() % 3 ? rng() % std::min<std::size_t>(2, f.size()) : below(f.size()); };
  switch (family) {
    case Family::bit_flip: {
      const std::size_t i = any_frame();
      if (f[i].empty()) f[i].push_back(std::byte{0});
      const std::uint64_t bits = 1 + below(8);
      c.what = "frame " + std::to_string(i) + ": " + std::to_string(bits) + " bits flipped at";
      for (std::uint64_t b = 0; b < bits; ++b) {
        const std::size_t at = below(f[i].size());
        f[i][at] ^= std::byte(1u << below(8));
        c.what += " " + std::to_string(at);
      }
      break;
    }
    case Family::truncation: {
      const auto how = below(3);
      if (how == 0 && f.size() > 1) {
        const std::size_t keep = 1 + below(f.size() - 1);
        f.resize(keep);
        c.what = "only the first " + std::to_string(keep) + " frames";
      } else if (how == 1) {
        const std::size_t at = header_boundaries[below(std::size(header_boundaries))];
        f[0].resize(at);
        c.what = "frame 0 cut at " + std::to_string(at) + " bytes";
      } else {
        const std::size_t i = 1 + below(f.size() - 1);
        const std::size_t at = below(f[i].size() + 1);
        f[i].resize(at == f[i].size() && at > 0 ? at - 1 : at);
        c.what = "frame " + std::to_string(i) + " cut at " + std::to_string(f[i].size()) + " bytes";
      }
      break;
    }
    case Family::frame_count: {
      const auto how = below(4);
      if (how == 0) {
        f.emplace_back(below(64));
        c.what = "an extra frame of " + std::to_string(f.back().size()) + " bytes";
      } else if (how == 1) {
        const std::size_t i = below(f.size());
        f.insert(f.begin() + static_cast<std::ptrdiff_t>(i), f[i]);
        c.what = "frame " + std::to_string(i) + " twice";
      } else if (how == 2 && f.size() > 2) {
        const std::size_t i = 1 + below(f.size() - 1);
        f.erase(f.begin() + static_cast<std::ptrdiff_t>(i));
        c.what = "frame " + std::to_string(i) + " removed";
      } else {
        const std::uint64_t n = get(f[0], field_count_at, 4) + (rng() % 2 ? 1 : -1);
        put(f[0], field_count_at, n & 0xffffffff, 4);
        c.what = "field count " + std::to_string(n & 0xffffffff) + " in the header";
      }
      break;
    }
    case Family::huge_length: {
      const std::uint64_t huge32[] = {0xffffffffu, 0x7fffffffu, 0x80000000u, 65, 1u << 20};
      const std::uint64_t huge64[] = {~std::uint64_t{0}, std::uint64_t{1} << 61, std::uint64_t{1} << 32,
                                      std::uint64_t{1} << 27};
      const auto how = below(5);
      if (how == 0 || f.size() < 2) {
        const auto v = huge32[below(std::size(huge32))];
        put(f[0], field_count_at, v, 4);
        c.what = "field count " + std::to_string(v);
      } else if (how == 1 && !layout.descriptors.empty()) {
        const auto& d = layout.descriptors[below(layout.descriptors.size())];
        const auto what = below(4);
        if (what == 0) {
          const auto v = huge64[below(std::size(huge64))];
          put(f[1], d.count, v, 8);
          c.what = "tuple count " + std::to_string(v);
        } else if (what == 1) {
          const std::uint64_t v = std::array<std::uint64_t, 3>{0, 0xffffffffu, 0x80000000u}[below(3)];
          put(f[1], d.components, v, 4);
          c.what = "components " + std::to_string(v);
        } else {
          put(f[1], what == 2 ? d.name_length : d.unit_length, 0xffff, 2);
          c.what = std::string(what == 2 ? "name" : "unit") + " length 65535";
        }
      } else if (how == 2 && !layout.text_lengths.empty()) {
        const auto at = layout.text_lengths[below(layout.text_lengths.size())];
        const auto v = huge32[below(std::size(huge32))];
        put(f[1], at, v, 4);
        c.what = "a text value's length " + std::to_string(v);
      } else {
        const auto v = huge32[below(std::size(huge32))];
        put(f[1], layout.map, v, 4);
        c.what = "map entry count " + std::to_string(v);
      }
      break;
    }
    case Family::dtype_unit: {
      if (layout.descriptors.empty()) {  // a field where the type has none
        protocol::Message m = base;
        const double values[6] = {1e-6, 2e-6, 3e-6, 4e-6, 5e-6, 6e-6};
        m.fields.push_back(protocol::Field::copy({"positions", protocol::DType::f64, 3, 2, "m"},
                                                 std::as_bytes(std::span<const double>(values))));
        f = frames_of(m);
        c.what = "an unexpected field 'positions'";
        break;
      }
      const std::size_t i = below(layout.descriptors.size());
      if (rng() % 2) {
        const std::uint64_t v = std::array<std::uint64_t, 6>{0, 1, 2, 3, 4, 255}[below(6)];
        put(f[1], layout.descriptors[i].dtype, v, 1);
        c.what = "field " + std::to_string(i) + " dtype " + std::to_string(v);
      } else {
        protocol::Message m = base;
        protocol::FieldDescriptor d = m.fields[i].descriptor();
        d.unit = std::array<const char*, 6>{"", "mm", "N", "m/s", "um", "kg"}[below(6)];
        m.fields[i] = protocol::Field::copy(d, m.fields[i].bytes());
        f = frames_of(m);
        c.what = "field " + std::to_string(i) + " unit '" + d.unit + "'";
      }
      break;
    }
    case Family::unknown_type: {
      const std::uint64_t v = std::array<std::uint64_t, 6>{0, 15, 16, 99, 0x7fff, 0xffff}[below(6)];
      put(f[0], type_at, v, 2);
      c.what = "type code " + std::to_string(v);
      break;
    }
    case Family::session_sequence: {
      if (rng() % 2) {
        const std::uint64_t s = get(f[0], session_at, 8);
        const std::uint64_t v = std::array<std::uint64_t, 5>{0, s + 1, s ^ (1ull << 63), ~std::uint64_t{0}, rng()}[below(5)];
        put(f[0], session_at, v, 8);
        c.what = "session " + std::to_string(v);
      } else {
        const std::uint64_t s = get(f[0], sequence_at, 8);
        const std::uint64_t v = std::array<std::uint64_t, 4>{s + 1 + below(1000), s - 1, ~std::uint64_t{0}, rng()}[below(4)];
        put(f[0], sequence_at, v, 8);
        c.what = "sequence " + std::to_string(v);
      }
      break;
    }
    case Family::bad_number: {
      const double v = specials[below(std::size(specials))];
      std::vector<std::size_t> f64_frames;
      for (std::size_t i = 0; i < base.fields.size(); ++i)
        if (base.fields[i].descriptor().dtype == protocol::DType::f64 && !base.fields[i].bytes().empty())
          f64_frames.push_back(2 + i);
      const auto where = f64_frames.empty() ? below(3) : below(4);
      if (where == 3) {
        const std::size_t i = f64_frames[below(f64_frames.size())];
        const std::size_t k = below(f[i].size() / 8);
        put(f[i], 8 * k, std::bit_cast<std::uint64_t>(v), 8);
        c.what = "array frame " + std::to_string(i) + " value " + std::to_string(k) + " = " + std::to_string(v);
      } else if (where == 2) {
        const std::uint64_t step = std::array<std::uint64_t, 4>{~std::uint64_t{0}, 1ull << 63, (1ull << 53) + 1, 999999}[below(4)];
        put(f[0], step_at, step, 8);
        c.what = "step " + std::to_string(step);
      } else {
        put(f[0], where == 0 ? time_at : dt_at, std::bit_cast<std::uint64_t>(v), 8);
        c.what = std::string(where == 0 ? "t" : "dt") + " = " + std::to_string(v);
      }
      break;
    }
    case Family::random_map: {
      std::vector<std::byte> meta(f[1].begin(), f[1].begin() + static_cast<std::ptrdiff_t>(layout.map));
      const std::uint64_t n = below(12);
      append(meta, n + (rng() % 8 == 0 ? 1 : 0), 4);  // sometimes one entry more than follow
      for (std::uint64_t i = 0; i < n; ++i) append_entry(meta, rng);
      if (rng() % 8 == 0) append(meta, rng(), static_cast<int>(1 + below(8)));  // trailing bytes
      f[1] = std::move(meta);
      c.what = "a random map of " + std::to_string(n) + " entries";
      break;
    }
    case Family::foreign_bytes: {
      const auto how = below(3);
      f.clear();
      const std::size_t frames = 1 + below(4);
      for (std::size_t i = 0; i < frames; ++i) {
        std::vector<std::byte> b(below(200));
        for (auto& x : b) x = std::byte(rng() & 0xff);
        f.push_back(std::move(b));
      }
      if (how == 1) {
        f[0].resize(std::max<std::size_t>(f[0].size(), 4));
        std::memcpy(f[0].data(), "PLXS", 4);
      } else if (how == 2) {
        f.assign(1, {});
        append(f[0], "GET / HTTP/1.1\r\nHost: localhost\r\n\r\n");
      }
      c.what = how == 2 ? "an HTTP request" : std::to_string(frames) + " random frames" + (how == 1 ? " after PLXS" : "");
      break;
    }
    case Family::version: {
      const std::uint64_t major = std::array<std::uint64_t, 4>{0, 2, 0xffff, 1}[below(4)];
      const std::uint64_t minor = rng() % 2 ? below(0x10000) : std::array<std::uint64_t, 3>{0, 9, 0xffff}[below(3)];
      put(f[0], major_at, major, 2);
      put(f[0], minor_at, minor, 2);
      if (rng() % 4 == 0) put(f[0], flags_at, rng(), 2);  // reserved flags: ignored on receipt
      c.what = "protocol " + std::to_string(major) + "." + std::to_string(minor);
      break;
    }
    case Family::map_flood: {
      std::vector<std::byte> meta(f[1].begin(), f[1].begin() + static_cast<std::ptrdiff_t>(layout.map));
      if (rng() % 2) {
        // Distinct keys of 3 bytes, each a boolean: 7 bytes an entry.
        const std::uint64_t n = flood_entries;
        append(meta, n, 4);
        for (std::uint64_t i = 0; i < n; ++i) {
          append(meta, 3, 2);
          append(meta, i & 0xffffff, 3);
          append(meta, 5, 1);
          append(meta, 1, 1);
        }
        c.what = "a map of " + std::to_string(n) + " distinct keys";
      } else {
        append(meta, 1, 4);
        append(meta, 6, 2);
        append(meta, "reason");
        append(meta, 3, 1);
        const std::size_t n = 7 * flood_entries;
        append(meta, n, 4);
        meta.resize(meta.size() + n, std::byte{'x'});
        c.what = "a text value of " + std::to_string(n) + " bytes";
      }
      f[1] = std::move(meta);
      break;
    }
  }
  return c;
}

std::vector<Case> Generator::boundary_truncations(const protocol::Message& base) {
  std::vector<Case> out;
  const Frames whole = frames_of(base);
  for (std::size_t keep = 1; keep < whole.size(); ++keep)
    out.push_back({Family::truncation, std::string(protocol::name(base.type())),
                   "only the first " + std::to_string(keep) + " frames", Frames(whole.begin(), whole.begin() + static_cast<std::ptrdiff_t>(keep))});
  for (std::size_t at : header_boundaries) {
    Frames f = whole;
    f[0].resize(at);
    out.push_back({Family::truncation, std::string(protocol::name(base.type())),
                   "frame 0 cut at " + std::to_string(at) + " bytes", std::move(f)});
  }
  return out;
}

std::string Generator::routing_id() {
  static const char* const roles[] = {"fluid", "membrane/0", "membrane/1", "coupler", "intruder", "membrane/0 "};
  const auto how = below(3);
  if (how == 0) return roles[below(std::size(roles))];
  std::string id(1 + below(how == 1 ? 16 : 255), '\0');
  for (auto& c : id) c = static_cast<char>(how == 1 ? 0x20 + below(0x5f) : below(256));
  if (id[0] == '\0') id[0] = '\x01';  // ids starting with 0 are ZeroMQ's own
  return id;
}

std::optional<protocol::DecodeError> ChannelMirror::take(const Frames& frames) {
  std::vector<std::span<const std::byte>> spans(frames.begin(), frames.end());
  protocol::Header h;
  try {
    h = protocol::decode(spans, limits_).header;
  } catch (const protocol::DecodeError& e) {
    return e;
  }
  try {
    channel_.check(h);
    next_ = h.sequence + 1;
  } catch (const protocol::DecodeError& e) {
    if (e.fault() == protocol::DecodeFault::out_of_order) next_ = h.sequence + 1;
    return e;
  }
  return std::nullopt;
}

}  // namespace plexus::fuzz

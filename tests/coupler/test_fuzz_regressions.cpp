// What the fuzzer (test_fuzz.cpp) found, pinned down at the codec (docs/conformance.md, "Fuzzing"):
//  - a control map of many distinct keys took quadratic time to decode (each key searched among
//    the ones before): one stranger's message of 700 kB held plexus-coupler for minutes.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <optional>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"

using namespace plexus;
using protocol::DecodeFault;

namespace {

using Frames = std::vector<std::vector<std::byte>>;

Frames frames_of(const protocol::Message& m) {
  const protocol::Frames encoded = protocol::encode(m);
  Frames out;
  for (std::size_t i = 0; i < encoded.count(); ++i) {
    const auto f = encoded.frame(i);
    out.emplace_back(f.begin(), f.end());
  }
  return out;
}

protocol::DecodeError refusal(const Frames& frames) {
  std::vector<std::span<const std::byte>> spans(frames.begin(), frames.end());
  try {
    protocol::decode(spans);
  } catch (const protocol::DecodeError& e) {
    return e;
  }
  throw std::runtime_error("the frames were decoded");
}

Frames with_map(std::uint32_t entries, const std::function<void(std::vector<std::byte>&, std::uint32_t)>& entry) {
  Frames f = frames_of(protocol::make_step_done(1, 1e-7));
  f[1].clear();
  for (int i = 0; i < 4; ++i) f[1].push_back(std::byte((entries >> (8 * i)) & 0xff));
  for (std::uint32_t i = 0; i < entries; ++i) entry(f[1], i);
  return f;
}

void boolean_entry(std::vector<std::byte>& f, std::uint32_t i) {  // a distinct key of 3 bytes, true
  for (std::byte b : {std::byte{3}, std::byte{0}, std::byte(i & 0xff), std::byte((i >> 8) & 0xff),
                      std::byte((i >> 16) & 0xff), std::byte{5}, std::byte{1}})
    f.push_back(b);
}

}  // namespace

// Watched failing (this session): before the max_map_entries check in read_map (codec.cpp), 100 000
// keys decoded after some 10 s of CPU each, and were not refused; Fuzz.IdleCouplerTakesStrangers then
// found the coupler deaf for over 100 s after 9 such messages.
TEST(FuzzRegressions, AMapOfManyDistinctKeysIsRefusedAtOnce) {
  const auto t0 = std::chrono::steady_clock::now();
  const protocol::DecodeError e = refusal(with_map(100000, boolean_entry));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
  EXPECT_EQ(e.fault(), DecodeFault::oversized);
  EXPECT_NE(e.got().find("100000 entries"), std::string::npos) << e.what();
  // The limit is far above what any message of docs/protocol.md 4 holds.
  const Frames at_limit = with_map(protocol::Limits{}.max_map_entries, boolean_entry);
  std::vector<std::span<const std::byte>> spans(at_limit.begin(), at_limit.end());
  EXPECT_EQ(protocol::decode(spans).map.entries().size(), protocol::Limits{}.max_map_entries);
}

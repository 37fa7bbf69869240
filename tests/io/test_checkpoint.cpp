// Checkpoints: bit-exact round trip (NaN payloads, denormals, signed zero, integer extremes),
// refusal of missing or mis-shaped datasets, and the previous checkpoint surviving a crash.
#include "error_message.hpp"
#include "io_test_support.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/checkpoint.hpp>

#include <gtest/gtest.h>

#include <bit>
#include <csignal>
#include <fstream>
#include <limits>

#include <sys/wait.h>
#include <unistd.h>

namespace plexus::io {
namespace {

namespace fs = std::filesystem;
using test::error_message;

// Doubles whose bits a conversion would disturb: quiet and signalling NaNs with payloads, the
// smallest and largest denormals, -0, infinities, and ordinary values.
std::vector<std::uint64_t> awkward_bits() {
  return {0x7ff8000000000001ull, 0xfff8dead0000beefull, 0x7ff0000000000001ull, 0x0000000000000001ull,
          0x800fffffffffffffull, 0x8000000000000000ull, 0x7ff0000000000000ull, 0xfff0000000000000ull,
          std::bit_cast<std::uint64_t>(0.1), std::bit_cast<std::uint64_t>(-1.0 / 3.0),
          std::bit_cast<std::uint64_t>(std::numeric_limits<double>::max()),
          std::bit_cast<std::uint64_t>(std::numeric_limits<double>::min())};
}

std::vector<double> awkward_doubles() {
  std::vector<double> values;
  for (std::uint64_t b : awkward_bits()) values.push_back(std::bit_cast<double>(b));
  return values;
}

void write_checkpoint(const fs::path& path, std::int64_t step) {
  CheckpointWriter writer(path);
  writer.write("fluid/populations", awkward_doubles(), {3, 4});
  const std::vector<std::int64_t> counters{std::numeric_limits<std::int64_t>::min(), -1, 0, step,
                                           std::numeric_limits<std::int64_t>::max()};
  writer.write("coupler/counters", counters, {5});
  std::vector<std::uint8_t> mask(256);
  for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = static_cast<std::uint8_t>(i);
  writer.write("fluid/solid", mask, {4, 8, 8});
  writer.set_attribute("step", step);
  writer.set_attribute("time", std::bit_cast<double>(0x7ff8000000000123ull));
  writer.set_attribute("scene", std::string("configs/main.toml"));
  writer.commit();
}

TEST(Checkpoint, RoundTripIsBitExact) {
  const fs::path path = test::scratch_directory() / "checkpoint.h5";
  write_checkpoint(path, 42);
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));

  const CheckpointReader reader(path);
  const std::vector<double> populations = reader.read_float64("fluid/populations", {3, 4});
  ASSERT_EQ(populations.size(), 12u);
  for (std::size_t i = 0; i < populations.size(); ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(populations[i]), awkward_bits()[i]) << "value " << i;
  }
  EXPECT_EQ(reader.read_int64("coupler/counters", {5}),
            (std::vector<std::int64_t>{std::numeric_limits<std::int64_t>::min(), -1, 0, 42,
                                       std::numeric_limits<std::int64_t>::max()}));
  const std::vector<std::uint8_t> mask = reader.read_uint8("fluid/solid", {4, 8, 8});
  for (std::size_t i = 0; i < mask.size(); ++i) EXPECT_EQ(mask[i], i);
  EXPECT_EQ(reader.int64_attribute("step"), 42);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(reader.float64_attribute("time")), 0x7ff8000000000123ull);
  EXPECT_EQ(reader.string_attribute("scene"), "configs/main.toml");
  EXPECT_TRUE(reader.contains("fluid/solid"));
  EXPECT_FALSE(reader.contains("membrane/positions"));
  EXPECT_EQ(reader.shape("fluid/solid"), (std::vector<std::size_t>{4, 8, 8}));
}

TEST(Checkpoint, MissingDatasetWrongShapeOrTypeIsRefusedNamingIt) {
  const fs::path path = test::scratch_directory() / "checkpoint.h5";
  write_checkpoint(path, 1);
  const CheckpointReader reader(path);
  const std::string missing = error_message([&] { reader.read_float64("membrane/positions", {10, 3}); });
  EXPECT_NE(missing.find("has no dataset 'membrane/positions'"), std::string::npos) << missing;
  const std::string shape = error_message([&] { reader.read_float64("fluid/populations", {4, 3}); });
  EXPECT_NE(shape.find("has shape (3, 4), expected (4, 3)"), std::string::npos) << shape;
  const std::string type = error_message([&] { reader.read_float64("coupler/counters", {5}); });
  EXPECT_NE(type.find("holds int64, expected float64"), std::string::npos) << type;
  const std::string attribute = error_message([&] { reader.int64_attribute("session"); });
  EXPECT_NE(attribute.find("has no attribute 'session'"), std::string::npos) << attribute;
  const std::string count = error_message([&] {
    CheckpointWriter writer(path.parent_path() / "other.h5");
    writer.write("x", awkward_doubles(), {5, 2});
  });
  EXPECT_NE(count.find("has 12 values but shape (5, 2)"), std::string::npos) << count;
}

TEST(Checkpoint, HdfErrorStackIsPartOfTheMessage) {
  const fs::path dir = test::scratch_directory();
  std::ofstream(dir / "not_hdf5.h5") << "plain text, not an HDF5 file";
  const std::string open = error_message([&] { CheckpointReader reader(dir / "not_hdf5.h5"); });
  EXPECT_NE(open.find("cannot open HDF5 file"), std::string::npos) << open;
  EXPECT_NE(open.find("HDF5 error stack:"), std::string::npos) << open;
  EXPECT_NE(open.find("H5Fopen"), std::string::npos) << open;

  const std::string twice = error_message([&] {
    CheckpointWriter writer(dir / "twice.h5");
    writer.write("x", awkward_doubles(), {12});
    writer.write("x", awkward_doubles(), {12});
  });
  EXPECT_NE(twice.find("cannot create dataset x"), std::string::npos) << twice;
  EXPECT_NE(twice.find("H5Dcreate2"), std::string::npos) << twice;
  EXPECT_FALSE(fs::exists(dir / "twice.h5.tmp"));

  const std::string absent = error_message([&] { CheckpointReader reader(dir / "absent.h5"); });
  EXPECT_NE(absent.find("does not exist"), std::string::npos) << absent;
}

TEST(Checkpoint, CrashWhileWritingLeavesThePreviousCheckpointIntact) {
  const fs::path path = test::scratch_directory() / "checkpoint.h5";
  write_checkpoint(path, 100);

  // An exception half-way: the writer is destroyed without commit().
  try {
    CheckpointWriter writer(path);
    writer.write("fluid/populations", std::vector<double>(12, 0.0), {3, 4});
    throw std::runtime_error("solver failed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
  EXPECT_EQ(CheckpointReader(path).int64_attribute("step"), 100);

  // The process killed half-way: the temporary file stays behind, the checkpoint is untouched.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    CheckpointWriter writer(path);
    writer.write("fluid/populations", std::vector<double>(12, 0.0), {3, 4});
    writer.set_attribute("step", std::int64_t{200});
    ::kill(::getpid(), SIGKILL);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_TRUE(fs::exists(path.string() + ".tmp"));
  const CheckpointReader reader(path);
  EXPECT_EQ(reader.int64_attribute("step"), 100);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(reader.read_float64("fluid/populations", {3, 4})[0]), awkward_bits()[0]);

  write_checkpoint(path, 300);  // the next checkpoint replaces the leftover temporary
  EXPECT_EQ(CheckpointReader(path).int64_attribute("step"), 300);
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
}

}  // namespace
}  // namespace plexus::io

// Checkpoints: named float64 / int64 / uint8 arrays and scalar attributes in one HDF5 file,
// read back bit for bit (no type conversion: NaN payloads and denormals survive).
// A checkpoint is built in "<path>.tmp" and renamed over <path> only by commit(), so a crash
// while writing leaves the previous checkpoint intact.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace plexus::io {

namespace h5 { class Handle; }

class CheckpointWriter {
 public:
  // Creates "<path>.tmp"; throws plexus::Error if the directory is not writable.
  explicit CheckpointWriter(std::filesystem::path path);
  // Removes the temporary file unless commit() succeeded.
  ~CheckpointWriter();
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;

  // `name` may contain '/' to group arrays ("fluid/populations"); shape is slowest index first
  // and its product must equal values.size().
  void write(const std::string& name, std::span<const double> values, const std::vector<std::size_t>& shape);
  void write(const std::string& name, std::span<const std::int64_t> values, const std::vector<std::size_t>& shape);
  void write(const std::string& name, std::span<const std::uint8_t> values, const std::vector<std::size_t>& shape);

  // Scalar attributes of the checkpoint (time, step, session, config hash...).
  void set_attribute(const std::string& name, double value);
  void set_attribute(const std::string& name, std::int64_t value);
  void set_attribute(const std::string& name, const std::string& value);

  // Closes the file, flushes it to disk and renames it over the checkpoint path.
  void commit();

 private:
  std::filesystem::path path_, tmp_;
  std::unique_ptr<h5::Handle> file_;
  bool committed_ = false;
};

class CheckpointReader {
 public:
  // Throws plexus::Error if the file is missing or not HDF5.
  explicit CheckpointReader(const std::filesystem::path& path);
  ~CheckpointReader();

  bool contains(const std::string& name) const;
  std::vector<std::size_t> shape(const std::string& name) const;
  // Whether the file has a scalar attribute of this name.
  bool has_attribute(const std::string& name) const;
  // The names of every dataset of element type float64 ("fluid/populations"), in file order.
  std::vector<std::string> float64_datasets() const;

  // Each read checks that the dataset exists, has the element type asked for and exactly
  // `expected_shape`, and throws plexus::Error naming the file and the dataset otherwise.
  std::vector<double> read_float64(const std::string& name, const std::vector<std::size_t>& expected_shape) const;
  std::vector<std::int64_t> read_int64(const std::string& name, const std::vector<std::size_t>& expected_shape) const;
  std::vector<std::uint8_t> read_uint8(const std::string& name, const std::vector<std::size_t>& expected_shape) const;
  // Rows [first, first + out.size() / row) of a float64 dataset of `expected_shape` (a row: the
  // values of one index of the first dimension), checked as above: a piece without the whole.
  void read_float64_rows(const std::string& name, const std::vector<std::size_t>& expected_shape, std::size_t first,
                         std::span<double> out) const;

  double float64_attribute(const std::string& name) const;
  std::int64_t int64_attribute(const std::string& name) const;
  std::string string_attribute(const std::string& name) const;

 private:
  std::filesystem::path path_;
  std::unique_ptr<h5::Handle> file_;
};

}  // namespace plexus::io

#include <plexus/io/checkpoint.hpp>

#include "hdf5.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/files.hpp>

#include <functional>
#include <numeric>

namespace plexus::io {

namespace fs = std::filesystem;

namespace {

// The element types a checkpoint holds: stored little-endian, read into native memory without conversion.
struct ElementType {
  const char* name;
  H5T_class_t type_class;
  std::size_t size;
  H5T_sign_t sign;  // H5T_SGN_ERROR for floating point
  hid_t file, memory;
};

ElementType float64() { return {"float64", H5T_FLOAT, 8, H5T_SGN_ERROR, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE}; }
ElementType int64() { return {"int64", H5T_INTEGER, 8, H5T_SGN_2, H5T_STD_I64LE, H5T_NATIVE_INT64}; }
ElementType uint8() { return {"uint8", H5T_INTEGER, 1, H5T_SGN_NONE, H5T_STD_U8LE, H5T_NATIVE_UINT8}; }

std::string describe_type(hid_t type) {
  const H5T_class_t c = H5Tget_class(type);
  const std::size_t bits = 8 * H5Tget_size(type);
  if (c == H5T_FLOAT) return "float" + std::to_string(bits);
  if (c == H5T_INTEGER) return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(bits);
  if (c == H5T_STRING) return "string";
  return "HDF5 type class " + std::to_string(static_cast<int>(c));
}

bool matches(hid_t type, const ElementType& e) {
  return H5Tget_class(type) == e.type_class && H5Tget_size(type) == e.size &&
         (e.type_class != H5T_INTEGER || H5Tget_sign(type) == e.sign);
}

std::string shape_text(const std::vector<std::size_t>& shape) {
  std::string text = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + ")";
}

// H5Lexists on every prefix of a '/'-separated name (it fails on a missing intermediate group).
bool link_exists(hid_t file, const std::string& name) {
  for (std::size_t end = name.find('/'); ; end = name.find('/', end + 1)) {
    const std::string prefix = name.substr(0, end);
    if (!prefix.empty() && H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (end == std::string::npos) return true;
  }
}

}  // namespace

CheckpointWriter::CheckpointWriter(fs::path path) : path_(std::move(path)), tmp_(path_.string() + ".tmp") {
  prepare_output_directory(path_.has_parent_path() ? path_.parent_path() : fs::path("."));
  h5::QuietErrors quiet;
  file_ = std::make_unique<h5::Handle>(h5::create_file(tmp_.string()));
}

CheckpointWriter::~CheckpointWriter() {
  if (committed_) return;
  file_.reset();
  std::error_code ignored;
  fs::remove(tmp_, ignored);
}

namespace {

void write_array(hid_t file, const fs::path& tmp, const std::string& name, const void* data, std::size_t size,
                 const std::vector<std::size_t>& shape, const ElementType& e) {
  const std::size_t count = std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>());
  if (shape.empty() || count != size) {
    throw Error("checkpoint " + tmp.string() + ": array '" + name + "' has " + std::to_string(size) +
                    " values but shape " + shape_text(shape),
                "give a non-empty shape whose product is the number of values");
  }
  h5::QuietErrors quiet;
  const std::vector<hsize_t> dims(shape.begin(), shape.end());
  h5::write_dataset(file, name, e.file, e.memory, data, dims);
}

}  // namespace

void CheckpointWriter::write(const std::string& name, std::span<const double> values,
                             const std::vector<std::size_t>& shape) {
  write_array(*file_, tmp_, name, values.data(), values.size(), shape, float64());
}

void CheckpointWriter::write(const std::string& name, std::span<const std::int64_t> values,
                             const std::vector<std::size_t>& shape) {
  write_array(*file_, tmp_, name, values.data(), values.size(), shape, int64());
}

void CheckpointWriter::write(const std::string& name, std::span<const std::uint8_t> values,
                             const std::vector<std::size_t>& shape) {
  write_array(*file_, tmp_, name, values.data(), values.size(), shape, uint8());
}

void CheckpointWriter::set_attribute(const std::string& name, double value) {
  h5::QuietErrors quiet;
  h5::write_attribute(*file_, name, value);
}

void CheckpointWriter::set_attribute(const std::string& name, std::int64_t value) {
  h5::QuietErrors quiet;
  h5::write_attribute(*file_, name, value);
}

void CheckpointWriter::set_attribute(const std::string& name, const std::string& value) {
  h5::QuietErrors quiet;
  h5::write_attribute(*file_, name, value);
}

void CheckpointWriter::commit() {
  {
    h5::QuietErrors quiet;
    file_->close("cannot close checkpoint " + tmp_.string());
  }
  commit_file(tmp_, path_);
  committed_ = true;
}

CheckpointReader::CheckpointReader(const fs::path& path) : path_(path) {
  if (!fs::exists(path_)) {
    throw Error("checkpoint " + path_.string() + " does not exist", "give the path of a checkpoint written by plexus");
  }
  h5::QuietErrors quiet;
  file_ = std::make_unique<h5::Handle>(h5::open_file_read_only(path_.string()));
}

CheckpointReader::~CheckpointReader() = default;

bool CheckpointReader::contains(const std::string& name) const {
  h5::QuietErrors quiet;
  return link_exists(*file_, name);
}

namespace {

h5::Handle open_dataset(hid_t file, const fs::path& path, const std::string& name) {
  if (!link_exists(file, name)) {
    throw Error("checkpoint " + path.string() + " has no dataset '" + name + "'",
                "restart from a checkpoint written by the same plexus version and scene");
  }
  return h5::check(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose,
                   "checkpoint " + path.string() + ": cannot open dataset '" + name + "'", "");
}

std::vector<std::size_t> dataset_shape(hid_t set) {
  h5::Handle space = h5::check(H5Dget_space(set), H5Sclose, "cannot read a dataset's shape", "");
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) h5::fail("cannot read a dataset's rank", "");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return {dims.begin(), dims.end()};
}

template <class T>
std::vector<T> read_array(hid_t file, const fs::path& path, const std::string& name,
                          const std::vector<std::size_t>& expected_shape, const ElementType& e) {
  h5::QuietErrors quiet;
  h5::Handle set = open_dataset(file, path, name);
  h5::Handle type = h5::check(H5Dget_type(set), H5Tclose, "cannot read the type of '" + name + "'", "");
  if (!matches(type, e)) {
    throw Error("checkpoint " + path.string() + ": dataset '" + name + "' holds " + describe_type(type) +
                    ", expected " + e.name,
                "restart from a checkpoint written by the same plexus version and scene");
  }
  const std::vector<std::size_t> shape = dataset_shape(set);
  if (shape != expected_shape) {
    throw Error("checkpoint " + path.string() + ": dataset '" + name + "' has shape " + shape_text(shape) +
                    ", expected " + shape_text(expected_shape),
                "restart with the scene (grid size, cell meshes) the checkpoint was written with");
  }
  std::vector<T> values(std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>()));
  h5::check(H5Dread(set, e.memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
            "checkpoint " + path.string() + ": cannot read dataset '" + name + "'", "the file may be damaged");
  return values;
}

h5::Handle open_attribute(hid_t file, const fs::path& path, const std::string& name) {
  if (H5Aexists(file, name.c_str()) <= 0) {
    throw Error("checkpoint " + path.string() + " has no attribute '" + name + "'",
                "restart from a checkpoint written by the same plexus version");
  }
  return h5::check(H5Aopen(file, name.c_str(), H5P_DEFAULT), H5Aclose,
                   "checkpoint " + path.string() + ": cannot open attribute '" + name + "'", "");
}

template <class T>
T read_scalar_attribute(hid_t file, const fs::path& path, const std::string& name, const ElementType& e) {
  h5::QuietErrors quiet;
  h5::Handle attr = open_attribute(file, path, name);
  h5::Handle type = h5::check(H5Aget_type(attr), H5Tclose, "cannot read the type of '" + name + "'", "");
  if (!matches(type, e)) {
    throw Error("checkpoint " + path.string() + ": attribute '" + name + "' is " + describe_type(type) +
                    ", expected " + e.name, "restart from a checkpoint written by the same plexus version");
  }
  T value{};
  h5::check(H5Aread(attr, e.memory, &value), "cannot read attribute '" + name + "'", "");
  return value;
}

}  // namespace

bool CheckpointReader::has_attribute(const std::string& name) const {
  h5::QuietErrors quiet;
  return H5Aexists(*file_, name.c_str()) > 0;
}

std::vector<std::string> CheckpointReader::float64_datasets() const {
  h5::QuietErrors quiet;
  std::vector<std::string> names;
  const auto visit = [](hid_t object, const char* name, const H5O_info_t* info, void* out) -> herr_t {
    if (info->type != H5O_TYPE_DATASET) return 0;
    const hid_t set = H5Dopen2(object, name, H5P_DEFAULT);
    if (set < 0) return 0;
    const hid_t type = H5Dget_type(set);
    if (type >= 0 && matches(type, float64())) static_cast<std::vector<std::string>*>(out)->push_back(name);
    if (type >= 0) H5Tclose(type);
    H5Dclose(set);
    return 0;
  };
  h5::check(H5Ovisit2(*file_, H5_INDEX_NAME, H5_ITER_INC, visit, &names, H5O_INFO_BASIC),
            "checkpoint " + path_.string() + ": cannot list its datasets", "the file may be damaged");
  return names;
}

std::vector<std::size_t> CheckpointReader::shape(const std::string& name) const {
  h5::QuietErrors quiet;
  return dataset_shape(open_dataset(*file_, path_, name));
}

std::vector<double> CheckpointReader::read_float64(const std::string& name,
                                                   const std::vector<std::size_t>& expected_shape) const {
  return read_array<double>(*file_, path_, name, expected_shape, float64());
}

void CheckpointReader::read_float64_rows(const std::string& name, const std::vector<std::size_t>& expected_shape,
                                         std::size_t first, std::span<double> out) const {
  h5::QuietErrors quiet;
  h5::Handle set = open_dataset(*file_, path_, name);
  h5::Handle type = h5::check(H5Dget_type(set), H5Tclose, "cannot read the type of '" + name + "'", "");
  const std::vector<std::size_t> shape = dataset_shape(set);
  if (!matches(type, float64()) || shape != expected_shape)
    throw Error("checkpoint " + path_.string() + ": dataset '" + name + "' holds " + describe_type(type) + " of shape " +
                    shape_text(shape) + ", expected float64 of shape " + shape_text(expected_shape),
                "restart with the scene (grid size, lattice) the checkpoint was written with");
  const std::size_t row = std::accumulate(shape.begin() + (shape.empty() ? 0 : 1), shape.end(), std::size_t{1},
                                          std::multiplies<>());
  if (shape.empty() || out.size() % row != 0 || first + out.size() / row > shape[0])
    throw Error("checkpoint " + path_.string() + ": rows " + std::to_string(first) + " + " +
                    std::to_string(out.size() / std::max<std::size_t>(row, 1)) + " of '" + name + "' outside its shape " +
                    shape_text(shape),
                "read rows within the dataset");
  if (out.empty()) return;
  std::vector<hsize_t> start(shape.size(), 0), count(shape.begin(), shape.end());
  start[0] = first;
  count[0] = out.size() / row;
  h5::Handle file_space = h5::check(H5Dget_space(set), H5Sclose, "cannot read a dataset's shape", "");
  h5::check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
            "checkpoint " + path_.string() + ": cannot select rows of '" + name + "'", "");
  h5::Handle memory_space = h5::check(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose,
                                      "cannot describe a piece of '" + name + "'", "");
  h5::check(H5Dread(set, float64().memory, memory_space, file_space, H5P_DEFAULT, out.data()),
            "checkpoint " + path_.string() + ": cannot read dataset '" + name + "'", "the file may be damaged");
}

std::vector<std::int64_t> CheckpointReader::read_int64(const std::string& name,
                                                       const std::vector<std::size_t>& expected_shape) const {
  return read_array<std::int64_t>(*file_, path_, name, expected_shape, int64());
}

std::vector<std::uint8_t> CheckpointReader::read_uint8(const std::string& name,
                                                       const std::vector<std::size_t>& expected_shape) const {
  return read_array<std::uint8_t>(*file_, path_, name, expected_shape, uint8());
}

double CheckpointReader::float64_attribute(const std::string& name) const {
  return read_scalar_attribute<double>(*file_, path_, name, float64());
}

std::int64_t CheckpointReader::int64_attribute(const std::string& name) const {
  return read_scalar_attribute<std::int64_t>(*file_, path_, name, int64());
}

std::string CheckpointReader::string_attribute(const std::string& name) const {
  h5::QuietErrors quiet;
  h5::Handle attr = open_attribute(*file_, path_, name);
  h5::Handle type = h5::check(H5Aget_type(attr), H5Tclose, "cannot read the type of '" + name + "'", "");
  if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0) {
    throw Error("checkpoint " + path_.string() + ": attribute '" + name + "' is " + describe_type(type) +
                    ", expected a fixed-length string", "restart from a checkpoint written by the same plexus version");
  }
  std::string value(H5Tget_size(type), '\0');
  h5::check(H5Aread(attr, type, value.data()), "cannot read attribute '" + name + "'", "");
  return value.substr(0, value.find('\0'));
}

}  // namespace plexus::io

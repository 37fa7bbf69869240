#include "io_test_support.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <stdexcept>

#include <sys/wait.h>

namespace plexus::io::test {

namespace fs = std::filesystem;

fs::path scratch_directory() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(PLEXUS_BINARY_DIR) / "test-io" / (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

namespace {

struct Id {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Id() {
    if (id >= 0) close(id);
  }
  operator hid_t() const { return id; }
};

hid_t must(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5 failed: " + what);
  return id;
}

}  // namespace

Array read_array(const fs::path& file, const std::string& dataset) {
  Id f{must(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), file.string()), H5Fclose};
  Id d{must(H5Dopen2(f, dataset.c_str(), H5P_DEFAULT), dataset), H5Dclose};
  Id space{must(H5Dget_space(d), "space"), H5Sclose};
  Id type{must(H5Dget_type(d), "type"), H5Tclose};
  Array a;
  a.dims.resize(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, a.dims.data(), nullptr);
  a.values.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  a.type_class = H5Tget_class(type);
  a.type_size = H5Tget_size(type);
  must(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.values.data()), "read " + dataset);
  return a;
}

namespace {

template <class T>
T read_attribute(const fs::path& file, const std::string& object, const std::string& name, hid_t memory) {
  Id f{must(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), file.string()), H5Fclose};
  Id a{must(H5Aopen_by_name(f, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), name), H5Aclose};
  T value{};
  must(H5Aread(a, memory, &value), name);
  return value;
}

}  // namespace

double read_double_attribute(const fs::path& file, const std::string& object, const std::string& name) {
  return read_attribute<double>(file, object, name, H5T_NATIVE_DOUBLE);
}

std::int64_t read_int64_attribute(const fs::path& file, const std::string& object, const std::string& name) {
  return read_attribute<std::int64_t>(file, object, name, H5T_NATIVE_INT64);
}

std::vector<double> read_double_array_attribute(const fs::path& file, const std::string& object,
                                                const std::string& name) {
  Id f{must(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), file.string()), H5Fclose};
  Id a{must(H5Aopen_by_name(f, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), name), H5Aclose};
  Id space{must(H5Aget_space(a), "space"), H5Sclose};
  std::vector<double> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  must(H5Aread(a, H5T_NATIVE_DOUBLE, values.data()), name);
  return values;
}

std::string read_string_attribute(const fs::path& file, const std::string& object, const std::string& name) {
  Id f{must(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), file.string()), H5Fclose};
  Id a{must(H5Aopen_by_name(f, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), name), H5Aclose};
  Id type{must(H5Aget_type(a), "type"), H5Tclose};
  std::string value(H5Tget_size(type), '\0');
  must(H5Aread(a, type, value.data()), name);
  return value.substr(0, value.find('\0'));
}

Command run(const std::string& command) {
  Command result{-1, ""};
  std::FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 512> buffer;
  while (std::fgets(buffer.data(), buffer.size(), pipe) != nullptr) result.output += buffer.data();
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

Command check_output(const std::string& mode, const fs::path& run_dir) {
  return run("/usr/bin/python3 " PLEXUS_SOURCE_DIR "/tests/io/check_output.py " + mode + " '" + run_dir.string() + "'");
}

}  // namespace plexus::io::test

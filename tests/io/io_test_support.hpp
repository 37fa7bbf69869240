// Helpers shared by the io tests: scratch directories, the HDF5 C API as an independent
// reader, and the Python companion check_output.py.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace plexus::io::test {

// An empty directory under the build tree, named after the running test.
std::filesystem::path scratch_directory();

struct Array {
  std::vector<hsize_t> dims;
  std::vector<double> values;  // converted to double by HDF5
  H5T_class_t type_class;
  std::size_t type_size;
};
Array read_array(const std::filesystem::path& file, const std::string& dataset);
double read_double_attribute(const std::filesystem::path& file, const std::string& object, const std::string& name);
std::int64_t read_int64_attribute(const std::filesystem::path& file, const std::string& object, const std::string& name);
std::vector<double> read_double_array_attribute(const std::filesystem::path& file, const std::string& object,
                                                const std::string& name);
std::string read_string_attribute(const std::filesystem::path& file, const std::string& object, const std::string& name);

struct Command {
  int exit_code;
  std::string output;  // stdout and stderr
};
Command run(const std::string& command);
// /usr/bin/python3 tests/io/check_output.py <mode> <run_dir>
Command check_output(const std::string& mode, const std::filesystem::path& run_dir);

}  // namespace plexus::io::test

// Internal: RAII handles over the HDF5 C API and errors that carry the HDF5 error stack.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace plexus::io::h5 {

// Owns one HDF5 identifier and closes it with the matching H5?close.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), close_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept;
  ~Handle() { reset(); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  // Closes now; throws plexus::Error if HDF5 reports a failure (a failed flush at file close).
  void close(const std::string& what);

 private:
  void reset() noexcept;
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

// Turns off HDF5's automatic printing of errors for its lifetime; failures are reported
// through plexus::Error with the stack text instead.
class QuietErrors {
 public:
  QuietErrors();
  ~QuietErrors();
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// Throws plexus::Error("<what>: <HDF5 error stack>", fix).
[[noreturn]] void fail(const std::string& what, const std::string& fix);
// Returns id wrapped in a Handle, or throws through fail() when id < 0.
Handle check(hid_t id, Handle::Closer close, const std::string& what, const std::string& fix);
void check(herr_t status, const std::string& what, const std::string& fix);

Handle create_file(const std::string& path);
Handle create_file(const std::string& path, hid_t access);  // with a file access property list
Handle open_file_read_only(const std::string& path);
Handle create_group(hid_t loc, const std::string& name);

// Writes a dense dataset of file type `file_type` from memory of type `memory_type`;
// names with '/' create the intermediate groups.
Handle write_dataset(hid_t loc, const std::string& name, hid_t file_type, hid_t memory_type,
                     const void* data, std::span<const hsize_t> dims);

void write_attribute(hid_t obj, const std::string& name, const std::string& value);
void write_attribute(hid_t obj, const std::string& name, double value);
void write_attribute(hid_t obj, const std::string& name, std::int64_t value);
void write_attribute(hid_t obj, const std::string& name, std::span<const double> values);

// Reading back what the writers store (used to resume a series after a restart).
double read_double_attribute(hid_t obj, const std::string& name);
std::int64_t read_int64_attribute(hid_t obj, const std::string& name);
std::vector<double> read_double_array_attribute(hid_t obj, const std::string& name);
// Names of the links in `group`, in creation order (files made by create_file / create_group).
std::vector<std::string> link_names(hid_t group);

}  // namespace plexus::io::h5

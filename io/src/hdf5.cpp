#include "hdf5.hpp"

#include <plexus/common/error.hpp>

namespace plexus::io::h5 {

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    reset();
    id_ = o.id_;
    close_ = o.close_;
    o.id_ = H5I_INVALID_HID;
  }
  return *this;
}

void Handle::reset() noexcept {
  if (id_ >= 0 && close_ != nullptr) close_(id_);
  id_ = H5I_INVALID_HID;
}

void Handle::close(const std::string& what) {
  const hid_t id = id_;
  id_ = H5I_INVALID_HID;
  if (id >= 0) check(close_(id), what, "check free disk space and that the file system is writable");
}

QuietErrors::QuietErrors() {
  H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

QuietErrors::~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

namespace {

herr_t append_error(unsigned n, const H5E_error2_t* e, void* client) {
  auto& text = *static_cast<std::string*>(client);
  text += "\n    #" + std::to_string(n) + " " + (e->func_name ? e->func_name : "?") + ": " +
          (e->desc ? e->desc : "");
  char minor[128] = "";
  if (H5Eget_msg(e->min_num, nullptr, minor, sizeof minor) > 0) text += std::string(" (") + minor + ")";
  return 0;
}

}  // namespace

void fail(const std::string& what, const std::string& fix) {
  std::string stack;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, append_error, &stack);
  H5Eclear2(H5E_DEFAULT);
  throw Error(what + (stack.empty() ? "" : "\n  HDF5 error stack:" + stack), fix);
}

Handle check(hid_t id, Handle::Closer close, const std::string& what, const std::string& fix) {
  if (id < 0) fail(what, fix);
  return Handle(id, close);
}

void check(herr_t status, const std::string& what, const std::string& fix) {
  if (status < 0) fail(what, fix);
}

namespace {

// Property list of type `cls` that keeps links in creation order, so a file lists its datasets
// in the order they were written.
Handle creation_ordered(hid_t cls) {
  Handle plist = check(H5Pcreate(cls), H5Pclose, "cannot create a property list", "");
  check(H5Pset_link_creation_order(plist, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "cannot track link creation order", "");
  return plist;
}

}  // namespace

Handle create_file(const std::string& path) { return create_file(path, H5P_DEFAULT); }

Handle create_file(const std::string& path, hid_t access) {
  return check(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, creation_ordered(H5P_FILE_CREATE), access), H5Fclose,
               "cannot create HDF5 file " + path, "check that the directory exists and is writable");
}

Handle open_file_read_only(const std::string& path) {
  return check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
               "cannot open HDF5 file " + path, "check the path; the file may be missing or not HDF5");
}

Handle create_group(hid_t loc, const std::string& name) {
  return check(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, creation_ordered(H5P_GROUP_CREATE), H5P_DEFAULT), H5Gclose,
               "cannot create HDF5 group " + name, "group names must be unique and contain no '/'");
}

Handle write_dataset(hid_t loc, const std::string& name, hid_t file_type, hid_t memory_type,
                     const void* data, std::span<const hsize_t> dims) {
  const std::string fix = "check free disk space and that the file system is writable";
  Handle space = check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
                       "cannot describe the shape of dataset " + name, fix);
  Handle lcpl = check(H5Pcreate(H5P_LINK_CREATE), H5Pclose, "cannot create a link property list", fix);
  check(H5Pset_create_intermediate_group(lcpl, 1), "cannot request intermediate groups", fix);
  Handle set = check(H5Dcreate2(loc, name.c_str(), file_type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT),
                     H5Dclose, "cannot create dataset " + name, "dataset names must be unique; " + fix);
  check(H5Dwrite(set, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "cannot write dataset " + name, fix);
  return set;
}

namespace {

void write_attribute(hid_t obj, const std::string& name, hid_t type, hid_t space, const void* value) {
  const std::string fix = "attribute names must be unique on one object";
  Handle attr = check(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                      "cannot create attribute " + name, fix);
  check(H5Awrite(attr, type, value), "cannot write attribute " + name, fix);
}

}  // namespace

void write_attribute(hid_t obj, const std::string& name, const std::string& value) {
  Handle type = check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot copy the string type", "");
  check(H5Tset_size(type, value.empty() ? 1 : value.size()), "cannot size a string attribute", "");
  Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a scalar dataspace", "");
  write_attribute(obj, name, type, space, value.empty() ? "" : value.c_str());
}

void write_attribute(hid_t obj, const std::string& name, double value) {
  Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a scalar dataspace", "");
  write_attribute(obj, name, H5T_NATIVE_DOUBLE, space, &value);
}

void write_attribute(hid_t obj, const std::string& name, std::int64_t value) {
  Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a scalar dataspace", "");
  write_attribute(obj, name, H5T_NATIVE_INT64, space, &value);
}

void write_attribute(hid_t obj, const std::string& name, std::span<const double> values) {
  const hsize_t n = values.size();
  Handle space = check(H5Screate_simple(1, &n, nullptr), H5Sclose, "cannot create a dataspace", "");
  write_attribute(obj, name, H5T_NATIVE_DOUBLE, space, values.data());
}

namespace {

Handle open_attribute(hid_t obj, const std::string& name) {
  return check(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose, "cannot open attribute " + name,
               "the file was not written by plexus or is damaged");
}

}  // namespace

double read_double_attribute(hid_t obj, const std::string& name) {
  double value = 0;
  check(H5Aread(open_attribute(obj, name), H5T_NATIVE_DOUBLE, &value), "cannot read attribute " + name, "");
  return value;
}

std::int64_t read_int64_attribute(hid_t obj, const std::string& name) {
  std::int64_t value = 0;
  check(H5Aread(open_attribute(obj, name), H5T_NATIVE_INT64, &value), "cannot read attribute " + name, "");
  return value;
}

std::vector<double> read_double_array_attribute(hid_t obj, const std::string& name) {
  Handle attr = open_attribute(obj, name);
  Handle space = check(H5Aget_space(attr), H5Sclose, "cannot read the shape of attribute " + name, "");
  std::vector<double> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  check(H5Aread(attr, H5T_NATIVE_DOUBLE, values.data()), "cannot read attribute " + name, "");
  return values;
}

std::vector<std::string> link_names(hid_t group) {
  H5G_info_t info;
  check(H5Gget_info(group, &info), "cannot list an HDF5 group", "");
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t size = H5Lget_name_by_idx(group, ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (size < 0) fail("cannot read a link name", "");
    std::string name(static_cast<std::size_t>(size) + 1, '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, i, name.data(), name.size(), H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(size));
    names.push_back(std::move(name));
  }
  return names;
}

}  // namespace plexus::io::h5

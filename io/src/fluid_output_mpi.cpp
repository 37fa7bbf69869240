#include <plexus/io/fluid_output_mpi.hpp>

#include "snapshot.hpp"

#include <plexus/common/error.hpp>
#include <plexus/io/files.hpp>

#include <set>
#include <type_traits>

namespace plexus::io {

namespace fs = std::filesystem;

namespace {

const std::string disk_fix = "check free disk space and that the file system is writable";

// write_node_field (snapshot.cpp) for a band of planes: the whole dataset, created by every rank
// (HDF5 metadata calls are collective), each rank writing its planes in one collective transfer.
xdmf::NodeAttribute write_band(hid_t loc, const NodeField& field, std::vector<std::size_t> node_dims,
                               std::array<std::size_t, 2> planes, Precision precision, const std::string& file) {
  if (field.components == 3) node_dims.push_back(3);
  const std::vector<hsize_t> dims(node_dims.begin(), node_dims.end());
  xdmf::StoredArray stored{file, "", node_dims, xdmf::NumberType::Float, 8};
  const bool single = precision == Precision::float32;
  hid_t file_type = single ? H5T_IEEE_F32LE : H5T_IEEE_F64LE, memory_type = H5T_NATIVE_DOUBLE;
  const void* values = nullptr;
  std::visit(
      [&](auto v) {
        using T = typename decltype(v)::value_type;
        values = v.data();
        if constexpr (std::is_same_v<T, std::uint8_t>) {
          stored.type = xdmf::NumberType::UChar;
          stored.precision = 1;
          file_type = H5T_STD_U8LE;
          memory_type = H5T_NATIVE_UINT8;
        } else {
          stored.precision = single ? 4 : 8;
          memory_type = std::is_same_v<T, float> ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE;
        }
      },
      field.values);
  const std::string& name = field.name;
  h5::Handle space = h5::check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
                               "cannot describe the shape of dataset " + name, disk_fix);
  h5::Handle set = h5::check(H5Dcreate2(loc, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                             H5Dclose, "cannot create dataset " + name, "dataset names must be unique; " + disk_fix);
  std::vector<hsize_t> start(dims.size(), 0), count = dims;
  start[0] = planes[0];
  count[0] = planes[1] - planes[0];
  h5::Handle memory = h5::check(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose,
                                "cannot describe the band of dataset " + name, disk_fix);
  if (count[0] > 0) {
    h5::check(H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
              "cannot select the band of dataset " + name, disk_fix);
  } else {  // a rank with no plane still takes part in the collective write
    H5Sselect_none(space);
    H5Sselect_none(memory);
  }
  h5::Handle transfer = h5::check(H5Pcreate(H5P_DATASET_XFER), H5Pclose, "cannot create a transfer property list", "");
  h5::check(H5Pset_dxpl_mpio(transfer, H5FD_MPIO_COLLECTIVE), "cannot ask for a collective transfer", "");
  static const double nothing = 0;
  h5::check(H5Dwrite(set, memory_type, memory, space, transfer, values ? values : &nothing),
            "cannot write dataset " + name, disk_fix);
  h5::write_attribute(set, "unit", field.unit);
  char path[512];
  if (H5Iget_name(set, path, sizeof path) < 0) h5::fail("cannot name dataset " + name, "");
  stored.dataset = path;
  return {field.name, field.components, stored};
}

}  // namespace

FluidSeriesWriterMpi::FluidSeriesWriterMpi(MPI_Comm comm, fs::path run_dir, UniformGrid grid, Precision precision,
                                           std::optional<std::int64_t> restart_step)
    : comm_(comm), run_dir_(std::move(run_dir)), grid_(grid), precision_(precision) {
  MPI_Comm_rank(comm_, &rank_);
  if (rank_ == 0) {
    index_.emplace(restart_step ? FluidSeriesWriter::resume(run_dir_, grid_, precision_, *restart_step)
                                : FluidSeriesWriter(run_dir_, grid_, precision_));
  }
  MPI_Barrier(comm_);  // the directory exists before any rank opens a file in it
}

fs::path FluidSeriesWriterMpi::write(std::int64_t step, double time, std::span<const NodeField> band,
                                     std::array<std::size_t, 2> planes) {
  const auto [nx, ny, nz] = grid_.nodes;
  if (planes[0] > planes[1] || planes[1] > nz)
    throw Error("fluid output: planes " + std::to_string(planes[0]) + " to " + std::to_string(planes[1]) + " of " +
                    std::to_string(nz),
                "give each rank a band of planes within the grid");
  if (index_) detail::check_snapshot_order("fluid output", step, time, index_->last_step_, index_->snapshots_);
  std::set<std::string> names;
  for (const NodeField& f : band) {
    detail::check_field(f, nx * ny * (planes[1] - planes[0]), "fluid output");
    if (!names.insert(f.name).second)
      throw Error("fluid output: field '" + f.name + "' given twice", "pass each field once per snapshot");
  }

  const std::string name = detail::snapshot_name("fluid", step);
  const fs::path path = run_dir_ / name;
  const fs::path tmp = path.string() + ".tmp";
  std::vector<xdmf::NodeAttribute> stored;
  try {
    h5::QuietErrors quiet;
    h5::Handle access = h5::check(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create a file access property list", "");
    h5::check(H5Pset_fapl_mpio(access, comm_, MPI_INFO_NULL), "cannot ask for MPI-IO", "");
    h5::Handle file = h5::create_file(tmp.string(), access);
    // Attributes as FluidSeriesWriter::write writes them (every rank the same values: HDF5 then
    // writes them once).
    detail::write_time_attributes(file, step, time);
    detail::write_grid_attributes(file, grid_);
    for (const NodeField& f : band) stored.push_back(write_band(file, f, {nz, ny, nx}, planes, precision_, name));
    file.close("cannot close " + tmp.string());  // collective: every rank's planes are in the file
    if (rank_ == 0) commit_file(tmp, path);
  } catch (...) {
    if (rank_ == 0) {
      std::error_code ignored;
      fs::remove(tmp, ignored);
    }
    throw;
  }
  if (index_) index_->add_to_index(step, time, name, stored);
  return path;
}

}  // namespace plexus::io

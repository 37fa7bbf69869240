// Time series as CSV: a header line with units, one row per sample, flushed as written so a
// killed run keeps every row it reported.
#pragma once
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace plexus::io {

struct CsvColumn {
  std::string name;  // "centroid_x"
  std::string unit;  // "m"; "1" for dimensionless
};

// The per-cell series of the output contract: time [s], centroid [m], volume [m^3], area [m^2],
// cross-section area [m^2] (the section parallel to the flow through the centroid, the seed's
// validation metric) and the Taylor deformation D = (L - B) / (L + B) of the longest and shortest
// axes in the shear plane [1].
std::vector<CsvColumn> cell_metrics_columns();

// "<run_dir>/cell_<id>.csv"
std::filesystem::path cell_metrics_path(const std::filesystem::path& run_dir, std::int64_t cell_id);

class CsvWriter {
 public:
  // Creates (truncates) `path` and writes the header "name [unit],...". Throws plexus::Error if the
  // file cannot be created or the header cannot be written (disk full).
  CsvWriter(const std::filesystem::path& path, std::vector<CsvColumn> columns);

  // Continues the series of a run restarted at `restart_time`: keeps the header and the rows whose
  // first column (time) is <= restart_time, drops the later ones (written after the checkpoint)
  // through an atomic rewrite, and appends from there. Throws plexus::Error if the file is
  // missing or its header differs from `columns`.
  static CsvWriter resume(const std::filesystem::path& path, std::vector<CsvColumn> columns, double restart_time);

  // One value per column, written with 17 significant digits (exact round trip) and flushed.
  void append(std::span<const double> row);

  const std::vector<CsvColumn>& columns() const { return columns_; }

 private:
  CsvWriter(const std::filesystem::path& path, std::vector<CsvColumn> columns, const char* mode);
  void flush();

  std::filesystem::path path_;
  std::vector<CsvColumn> columns_;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_;
};

}  // namespace plexus::io

// A named array of per-node values handed to a writer: a view, the caller keeps the data.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <variant>

namespace plexus::io {

// Storage precision of floating-point output (float32 halves the size of fluid snapshots).
enum class Precision { float64, float32 };

// `components` values per node (1 = scalar, 3 = vector), node-major:
// value c of node n is values[c + components * n]. uint8 fields (solid mask) are stored as uint8,
// floating-point fields in the writer's Precision.
struct NodeField {
  std::string name;  // dataset name, e.g. "velocity"; no '/'
  std::string unit;  // SI unit written as the dataset's "unit" attribute, e.g. "m/s"; "1" if none
  int components = 1;
  std::variant<std::span<const double>, std::span<const float>, std::span<const std::uint8_t>> values;
};

}  // namespace plexus::io

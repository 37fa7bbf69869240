// Internal: XDMF 2 text for the series indices (http://xdmf.org/index.php/XDMF_Model_and_Format).
// Arrays are described slowest index first, as HDF5 stores them: a field on an nx*ny*nz grid
// with x fastest is "nz ny nx" (and "nz ny nx 3" for a vector).
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace plexus::io::xdmf {

enum class NumberType { Float, Int, UChar };

// One HDF5 dataset as an XDMF DataItem refers to it.
struct StoredArray {
  std::string file;                 // file name relative to the .xdmf file
  std::string dataset;              // "/velocity"
  std::vector<std::size_t> dims;    // slowest first, as in the HDF5 file
  NumberType type = NumberType::Float;
  int precision = 8;                // bytes per value
};

// A node-centred attribute: 1 component = Scalar, 3 = Vector.
struct NodeAttribute {
  std::string name;
  int components = 1;
  StoredArray array;
};

std::string number(double value);  // 17 significant digits, enough to round-trip a double
std::string dims_text(const std::vector<std::size_t>& dims);
std::string data_item(const StoredArray& a, const std::string& indent);
std::string attributes(const std::vector<NodeAttribute>& list, const std::string& indent);
// The whole file: <Xdmf><Domain> with one temporal collection named `name` holding `grids`.
std::string temporal_collection_document(const std::string& name, const std::string& grids);

}  // namespace plexus::io::xdmf

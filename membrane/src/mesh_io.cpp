#include "plexus/membrane/mesh_io.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <istream>
#include <optional>
#include <ostream>
#include <sstream>
#include <string_view>
#include <vector>

#include "plexus/common/error.hpp"
#include "plexus/membrane/topology.hpp"

namespace plexus::membrane {
namespace {

const char* const kFixFile =
    "write the mesh as a closed triangle mesh in ASCII or binary little-endian PLY, or in OFF "
    "(e.g. from MeshLab or Blender)";

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t\r\n") - first + 1);
}

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> words;
  while (!(s = trim(s)).empty()) {
    const auto end = std::min(s.find_first_of(" \t\r\n"), s.size());
    words.push_back(s.substr(0, end));
    s.remove_prefix(end);
  }
  return words;
}

template <class T>
std::optional<T> parse(std::string_view word) {
  T value{};
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (error != std::errc() || end != word.data() + word.size()) return std::nullopt;
  return value;
}

std::string shortest(double value) {
  std::array<char, 32> buffer;
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

// Checks what the formats cannot express: faces with three in-range corners, finite nodes, and a
// closed, manifold, outward-oriented surface. Errors name the source.
Mesh checked(Mesh mesh, const std::string& source) {
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    if (!mesh.vertices.col(v).allFinite()) {
      throw Error(source + ": vertex " + std::to_string(v) + " has a non-finite coordinate", kFixFile);
    }
  }
  try {
    build_topology(mesh);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what(), e.fix());
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// PLY (Turk 1994, http://paulbourke.net/dataformats/ply/)

struct ScalarType {
  int bytes;
  bool integer;
  bool is_signed;
};

std::optional<ScalarType> scalar_type(std::string_view name) {
  if (name == "char" || name == "int8") return ScalarType{1, true, true};
  if (name == "uchar" || name == "uint8") return ScalarType{1, true, false};
  if (name == "short" || name == "int16") return ScalarType{2, true, true};
  if (name == "ushort" || name == "uint16") return ScalarType{2, true, false};
  if (name == "int" || name == "int32") return ScalarType{4, true, true};
  if (name == "uint" || name == "uint32") return ScalarType{4, true, false};
  if (name == "float" || name == "float32") return ScalarType{4, false, true};
  if (name == "double" || name == "float64") return ScalarType{8, false, true};
  return std::nullopt;
}

struct Property {
  std::string name;
  ScalarType type;
  std::optional<ScalarType> list_count;  // set for "property list <count> <item> name"
};

struct Element {
  std::string name;
  long long count;
  std::vector<Property> properties;
};

// Reads the element data one scalar at a time, as ASCII words or little-endian bytes.
class PlyScalars {
 public:
  PlyScalars(std::istream& in, bool binary) : in_(in), binary_(binary) {}

  // nullopt at the end of the input or on a word that is not a number of that type.
  std::optional<double> next(const ScalarType& type) {
    if (!binary_) {
      std::string word;
      if (!(in_ >> word)) return std::nullopt;
      if (type.integer) {
        const auto value = parse<long long>(word);
        return value ? std::optional<double>(static_cast<double>(*value)) : std::nullopt;
      }
      return parse<double>(word);
    }
    std::array<unsigned char, 8> bytes{};
    if (!in_.read(reinterpret_cast<char*>(bytes.data()), type.bytes)) return std::nullopt;
    if constexpr (std::endian::native == std::endian::big) std::reverse(bytes.begin(), bytes.begin() + type.bytes);
    return decode(bytes, type);
  }

  bool at_end() {
    if (binary_) return in_.peek() == std::char_traits<char>::eof();
    std::string word;
    return !(in_ >> word);
  }

 private:
  static double decode(const std::array<unsigned char, 8>& b, const ScalarType& type) {
    const auto as = [&b]<class T>(T value) {
      std::memcpy(&value, b.data(), sizeof(T));
      return static_cast<double>(value);
    };
    if (!type.integer) return type.bytes == 4 ? as(float{}) : as(double{});
    switch (type.bytes) {
      case 1: return type.is_signed ? as(std::int8_t{}) : as(std::uint8_t{});
      case 2: return type.is_signed ? as(std::int16_t{}) : as(std::uint16_t{});
      default: return type.is_signed ? as(std::int32_t{}) : as(std::uint32_t{});
    }
  }

  std::istream& in_;
  bool binary_;
};

}  // namespace

Mesh read_ply(std::istream& in, const std::string& source) {
  const auto error = [&source](const std::string& cause) { return Error(source + ": " + cause, kFixFile); };

  std::string line;
  if (!std::getline(in, line) || trim(line) != "ply") throw error("not a PLY file (the first line is not 'ply')");
  std::optional<bool> binary;
  std::vector<Element> elements;
  for (int number = 2;; ++number) {
    if (!std::getline(in, line)) throw error("truncated: the PLY header has no 'end_header' line");
    const auto words = split(line);
    const std::string at = "PLY header line " + std::to_string(number) + " '" + std::string(trim(line)) + "'";
    if (words.empty() || words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "end_header") break;
    if (words[0] == "format") {
      if (words.size() != 3 || words[2] != "1.0") throw error(at + ": expected 'format <type> 1.0'");
      if (words[1] == "ascii") {
        binary = false;
      } else if (words[1] == "binary_little_endian") {
        binary = true;
      } else {
        throw error(at + ": only ascii and binary_little_endian PLY are read");
      }
    } else if (words[0] == "element") {
      const auto count = words.size() == 3 ? parse<long long>(words[2]) : std::nullopt;
      if (!count || *count < 0) throw error(at + ": expected 'element <name> <count>'");
      elements.push_back({std::string(words[1]), *count, {}});
    } else if (words[0] == "property") {
      if (elements.empty()) throw error(at + ": property before any element");
      const bool list = words.size() == 5 && words[1] == "list";
      const auto count_type = list ? scalar_type(words[2]) : std::nullopt;
      const auto type = scalar_type(words[list ? 3 : 1]);
      if ((words.size() != 3 && !list) || !type || (list && (!count_type || !count_type->integer))) {
        throw error(at + ": expected 'property <type> <name>' or 'property list <integer type> <type> <name>'");
      }
      elements.back().properties.push_back({std::string(words.back()), *type, count_type});
    } else {
      throw error(at + ": not a PLY header keyword");
    }
  }
  if (!binary) throw error("the PLY header has no 'format' line");

  const auto find_element = [&](const char* name) {
    const auto it = std::find_if(elements.begin(), elements.end(), [name](const Element& e) { return e.name == name; });
    if (it == elements.end()) throw error(std::string("the PLY header declares no '") + name + "' element");
    return it - elements.begin();
  };
  const auto vertex_element = find_element("vertex");
  const auto face_element = find_element("face");
  const auto find_property = [&](std::ptrdiff_t element, auto accept, const char* what) {
    const auto& p = elements[element].properties;
    const auto it = std::find_if(p.begin(), p.end(), accept);
    if (it == p.end()) throw error(std::string("the PLY header declares no ") + what);
    return static_cast<int>(it - p.begin());
  };
  std::array<int, 3> xyz{};
  for (int k = 0; k < 3; ++k) {
    const std::string name(1, "xyz"[k]);
    xyz[k] = find_property(vertex_element, [&](const Property& p) { return p.name == name && !p.list_count; },
                           ("scalar vertex property '" + name + "'").c_str());
  }
  const int corners = find_property(
      face_element,
      [](const Property& p) { return p.list_count && (p.name == "vertex_indices" || p.name == "vertex_index"); },
      "face list property 'vertex_indices'");

  Mesh mesh;
  mesh.vertices.resize(3, elements[vertex_element].count);
  mesh.triangles.resize(elements[face_element].count);
  PlyScalars scalars(in, *binary);
  for (std::ptrdiff_t e = 0; e < static_cast<std::ptrdiff_t>(elements.size()); ++e) {
    const Element& element = elements[e];
    for (long long item = 0; item < element.count; ++item) {
      const auto value = [&](const ScalarType& type) {
        const auto v = scalars.next(type);
        if (!v) {
          throw error("truncated or malformed: no valid value for " + element.name + " " + std::to_string(item) +
                      " (the header declares " + std::to_string(element.count) + ")");
        }
        return *v;
      };
      for (int p = 0; p < static_cast<int>(element.properties.size()); ++p) {
        const Property& property = element.properties[p];
        if (!property.list_count) {
          const double v = value(property.type);
          if (e == vertex_element) {
            for (int k = 0; k < 3; ++k) {
              if (p == xyz[k]) mesh.vertices(k, item) = v;
            }
          }
          continue;
        }
        const double n = value(*property.list_count);
        const bool is_corners = e == face_element && p == corners;
        if (is_corners && n != 3) {
          throw error("face " + std::to_string(item) + " has " + shortest(n) +
                      " corners: only triangle meshes are accepted (triangulate it first)");
        }
        for (double k = 0; k < n; ++k) {
          const double index = value(property.type);
          if (!is_corners) continue;
          if (!(index >= 0 && index < static_cast<double>(mesh.vertices.cols()))) {
            throw error("face " + std::to_string(item) + " refers to vertex " + shortest(index) + ", but the file has " +
                        std::to_string(mesh.vertices.cols()) + " vertices");
          }
          mesh.triangles[item][static_cast<int>(k)] = static_cast<int>(index);
        }
      }
    }
  }
  if (!scalars.at_end()) throw error("unexpected data after the last element the header declares");
  return checked(std::move(mesh), source);
}

void write_ply(const Mesh& mesh, std::ostream& out) {
  out << "ply\nformat ascii 1.0\n"
      << "comment plexus membrane mesh: lengths in metres, triangles counter-clockwise seen from outside\n"
      << "element vertex " << mesh.vertex_count() << "\n"
      << "property double x\nproperty double y\nproperty double z\n"
      << "element face " << mesh.triangle_count() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    out << shortest(mesh.vertices(0, v)) << ' ' << shortest(mesh.vertices(1, v)) << ' '
        << shortest(mesh.vertices(2, v)) << '\n';
  }
  for (const auto& [a, b, c] : mesh.triangles) out << "3 " << a << ' ' << b << ' ' << c << '\n';
}

// ---------------------------------------------------------------------------------------------
// OFF (Geomview): "OFF", then "<vertices> <faces> <edges>", one vertex "x y z" per line, one face
// "n i0 .. i(n-1) [colour]" per line; '#' starts a comment.

Mesh read_off(std::istream& in, const std::string& source) {
  const auto error = [&source](const std::string& cause) { return Error(source + ": " + cause, kFixFile); };

  struct Line {
    int number;
    std::vector<std::string_view> words;
  };
  std::vector<std::string> text;
  for (std::string line; std::getline(in, line);) text.push_back(line.substr(0, line.find('#')));
  std::vector<Line> lines;
  for (std::size_t i = 0; i < text.size(); ++i) {
    auto words = split(text[i]);
    if (!words.empty()) lines.push_back({static_cast<int>(i) + 1, std::move(words)});
  }
  if (lines.empty() || lines[0].words[0] != "OFF") throw error("not an OFF file (it does not start with 'OFF')");

  // The counts follow "OFF" on the same line or on the next.
  std::vector<std::string_view> counts(lines[0].words.begin() + 1, lines[0].words.end());
  std::size_t next = 1;
  if (counts.empty() && next < lines.size()) counts = lines[next++].words;
  const auto vertices = counts.size() >= 2 ? parse<int>(counts[0]) : std::nullopt;
  const auto faces = counts.size() >= 2 ? parse<int>(counts[1]) : std::nullopt;
  if (!vertices || !faces || *vertices < 0 || *faces < 0 || counts.size() > 3) {
    throw error("expected the counts '<vertices> <faces> <edges>' after 'OFF'");
  }
  if (lines.size() - next < static_cast<std::size_t>(*vertices) + static_cast<std::size_t>(*faces)) {
    throw error("truncated: the header declares " + std::to_string(*vertices) + " vertices and " +
                std::to_string(*faces) + " faces, but only " + std::to_string(lines.size() - next) +
                " data lines follow");
  }

  Mesh mesh;
  mesh.vertices.resize(3, *vertices);
  for (int v = 0; v < *vertices; ++v) {
    const Line& line = lines[next++];
    for (int k = 0; k < 3; ++k) {
      const auto x = line.words.size() == 3 ? parse<double>(line.words[k]) : std::nullopt;
      if (!x) throw error("line " + std::to_string(line.number) + ": vertex " + std::to_string(v) + " is not 'x y z'");
      mesh.vertices(k, v) = *x;
    }
  }
  mesh.triangles.resize(*faces);
  for (int f = 0; f < *faces; ++f) {
    const Line& line = lines[next++];
    const auto n = parse<int>(line.words[0]);
    if (n && *n != 3) {
      throw error("line " + std::to_string(line.number) + ": face " + std::to_string(f) + " has " + std::to_string(*n) +
                  " corners: only triangle meshes are accepted (triangulate it first)");
    }
    for (int k = 0; k < 3; ++k) {
      const auto index = n && line.words.size() >= 4 ? parse<int>(line.words[1 + k]) : std::nullopt;
      if (!index || *index < 0 || *index >= *vertices) {
        throw error("line " + std::to_string(line.number) + ": face " + std::to_string(f) +
                    " is not '3 i j k' with vertex indices 0 .. " + std::to_string(*vertices - 1));
      }
      mesh.triangles[f][k] = *index;
    }
  }
  if (next != lines.size()) {
    throw error("line " + std::to_string(lines[next].number) + ": unexpected data after the last face");
  }
  return checked(std::move(mesh), source);
}

void write_off(const Mesh& mesh, std::ostream& out) {
  out << "OFF\n# plexus membrane mesh: lengths in metres, triangles counter-clockwise seen from outside\n"
      << mesh.vertex_count() << ' ' << mesh.triangle_count() << " 0\n";
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    out << shortest(mesh.vertices(0, v)) << ' ' << shortest(mesh.vertices(1, v)) << ' '
        << shortest(mesh.vertices(2, v)) << '\n';
  }
  for (const auto& [a, b, c] : mesh.triangles) out << "3 " << a << ' ' << b << ' ' << c << '\n';
}

// ---------------------------------------------------------------------------------------------

namespace {

enum class FileFormat { ply, off };

FileFormat format_of(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension == ".ply") return FileFormat::ply;
  if (extension == ".off") return FileFormat::off;
  throw Error(path.string() + ": unknown mesh format '" + extension + "'",
              "give a .ply or .off file");
}

}  // namespace

Mesh read_mesh(const std::filesystem::path& path) {
  const FileFormat format = format_of(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open the mesh file", "check the path and its permissions");
  return format == FileFormat::ply ? read_ply(in, path.string()) : read_off(in, path.string());
}

void write_mesh(const Mesh& mesh, const std::filesystem::path& path) {
  const FileFormat format = format_of(path);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path.string() + ": cannot create the mesh file", "check that the directory exists and is writable");
  format == FileFormat::ply ? write_ply(mesh, out) : write_off(mesh, out);
  out.close();
  if (!out) throw Error(path.string() + ": writing the mesh failed", "check the free disk space");
}

}  // namespace plexus::membrane

#include <plexus/io/names.hpp>

#include <plexus/common/error.hpp>

#include <algorithm>

namespace plexus::io {

namespace fs = std::filesystem;

namespace {

std::string why_component(std::string_view c) {
  if (c.empty()) return "has an empty part (a leading, doubled or trailing '/')";
  if (c == "." || c == "..") return "contains '" + std::string(c) + "' (it could leave the directory)";
  if (c.size() > 255) return "has a part longer than 255 bytes";
  for (const char ch : c) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '\\') return "contains a backslash";
    if (u < 0x20 || u == 0x7f) return "contains a control character (byte " + std::to_string(u) + ")";
  }
  return {};
}

}  // namespace

std::string why_not_plain(std::string_view name, bool separators_allowed) {
  if (name.empty()) return "is empty";
  if (name.front() == '/') return "is absolute";
  if (!separators_allowed && name.find('/') != std::string_view::npos)
    return "contains '/' (a plain file name inside the directory is expected)";
  for (std::size_t start = 0;;) {
    const std::size_t end = name.find('/', start);
    const std::string why = why_component(name.substr(start, end == std::string_view::npos ? end : end - start));
    if (!why.empty()) return why;
    if (end == std::string_view::npos) return {};
    start = end + 1;
  }
}

bool is_plain_file_name(std::string_view name) { return why_not_plain(name, false).empty(); }
bool is_plain_relative_path(std::string_view path) { return why_not_plain(path, true).empty(); }

fs::path inside(const fs::path& dir, std::string_view name, bool separators_allowed, const std::string& who,
                const std::string& what) {
  const std::string fix = separators_allowed
                              ? "give a relative path of plain names inside the directory, e.g. geometry/plexus.png"
                              : "give a plain file name inside the directory, e.g. fluid.h5";
  const std::string shown(name.substr(0, 200));
  const std::string why = why_not_plain(name, separators_allowed);
  if (!why.empty()) throw Error(who + " gave the " + what + " '" + shown + "', which " + why, fix);
  const fs::path path = dir / fs::path(std::string(name));
  // A symlink on the way (dir/geometry -> /etc) must not lead out either.
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(dir, ec);
  const fs::path resolved = fs::weakly_canonical(path, ec);
  if (!ec) {
    const auto mismatch = std::mismatch(base.begin(), base.end(), resolved.begin(), resolved.end());
    if (mismatch.first != base.end())
      throw Error(who + " gave the " + what + " '" + shown + "', which resolves to " + resolved.string() +
                      ", outside " + base.string(),
                  "remove the symbolic link that leads out of the directory");
  }
  return path;
}

}  // namespace plexus::io

// File names that come from outside a process (a WELCOME attachment, a CHECKPOINT_DONE list, the
// text of checkpoints/latest): they name files *inside* a directory the process was given, never
// anywhere else (docs/protocol.md 4.3, "Names"). A name that could leave the directory (absolute,
// "..", a symlink out) is refused with an error naming who sent it.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace plexus::io {

// A plain file name: not empty, not "." or "..", no '/' or '\', no control characters (NUL, newline),
// at most 255 bytes. The names of checkpoint files and of checkpoint directories.
bool is_plain_file_name(std::string_view name);

// A relative path of plain file names joined by '/' ("geometry/plexus.png"): the names of WELCOME
// attachments, relative to the scene's folder. No empty component ("a//b"), no "." or "..".
bool is_plain_relative_path(std::string_view path);

// Why `name` is not plain, for an error message: "is absolute", "contains '..'", ...
std::string why_not_plain(std::string_view name, bool separators_allowed);

// dir / name for a name checked by is_plain_relative_path (or is_plain_file_name when
// `separators_allowed` is false); throws plexus::Error "<who> gave the <what> '<name>', which <why>"
// otherwise. Also refuses a name whose existing parts resolve (through a symlink) outside `dir`.
std::filesystem::path inside(const std::filesystem::path& dir, std::string_view name, bool separators_allowed,
                             const std::string& who, const std::string& what);

}  // namespace plexus::io

// Run-directory helpers: a writable directory, and files replaced atomically.
#pragma once
#include <filesystem>
#include <string_view>

namespace plexus::io {

// Creates `dir` (and its parents) if missing and checks that a file can be created in it.
// Throws plexus::Error naming the directory and the system's reason.
void prepare_output_directory(const std::filesystem::path& dir);

// Replaces `path` by `contents` through "<path>.tmp", fsync and rename, so a reader (or a
// process killed half-way) sees either the previous file or the new one, never a part.
void write_file_atomically(const std::filesystem::path& path, std::string_view contents);

// fsyncs `tmp`, renames it over `path` and fsyncs the directory (the commit step shared by
// every atomic write in this library).
void commit_file(const std::filesystem::path& tmp, const std::filesystem::path& path);

}  // namespace plexus::io

#include <plexus/io/files.hpp>

#include <plexus/common/error.hpp>

#include <cerrno>
#include <cstring>
#include <string>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace plexus::io {

namespace fs = std::filesystem;

namespace {

std::string os_reason() { return std::strerror(errno); }

void fsync_path(const fs::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) throw Error("cannot open " + path.string() + " to flush it: " + os_reason(), "check the file system");
  const int status = ::fsync(fd);
  const std::string reason = os_reason();
  ::close(fd);
  if (status != 0) {
    throw Error("cannot flush " + path.string() + " to disk: " + reason,
                "check free disk space and that the file system is writable");
  }
}

}  // namespace

void prepare_output_directory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    throw Error("cannot create output directory " + dir.string() + ": " + ec.message(),
                "choose an output directory whose parent exists and is writable");
  }
  // A probe file rather than access(W_OK): root passes access() on read-only mounts such as /proc.
  const fs::path probe = dir / ".plexus_write_probe";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    throw Error("output directory " + dir.string() + " is not writable: " + os_reason(),
                "choose another output directory or fix its permissions");
  }
  ::close(fd);
  ::unlink(probe.c_str());
}

void commit_file(const fs::path& tmp, const fs::path& path) {
  fsync_path(tmp, O_RDONLY);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    throw Error("cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message(),
                "check that the output directory is writable");
  }
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  fsync_path(dir, O_RDONLY | O_DIRECTORY);
}

void write_file_atomically(const fs::path& path, std::string_view contents) {
  const fs::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    throw Error("cannot create " + tmp.string() + ": " + os_reason(),
                "check that the output directory exists and is writable");
  }
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string reason = os_reason();
      ::close(fd);
      ::unlink(tmp.c_str());
      throw Error("cannot write " + tmp.string() + ": " + reason, "check free disk space");
    }
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  commit_file(tmp, path);
}

}  // namespace plexus::io

#include "plexus/transport/curve.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include <zmq.h>

#include "plexus/common/error.hpp"

namespace plexus::transport {

CurveKeyPair generate_curve_keypair() {
  char public_key[41], secret_key[41];
  if (zmq_curve_keypair(public_key, secret_key) != 0) {
    throw plexus::Error(std::string("cannot generate a CURVE key pair: ") + zmq_strerror(zmq_errno()),
                        "install a libzmq built with libsodium (Debian's libzmq5 is)");
  }
  return {public_key, secret_key};
}

bool is_z85_key(const std::string& key) {
  std::uint8_t decoded[32];
  return key.size() == 40 && zmq_z85_decode(decoded, key.c_str()) != nullptr;
}

void write_key_file(const std::string& path, const std::string& key_z85, const std::string& comment) {
  if (!is_z85_key(key_z85)) {
    throw plexus::Error("refusing to write " + path + ": the key is not 40 Z85 characters",
                        "pass a key from generate_curve_keypair()");
  }
  {
    std::ofstream out(path, std::ios::trunc);
    out << "# " << comment << "\n" << key_z85 << "\n";
    if (!out) throw plexus::Error("cannot write key file " + path, "check that its directory exists and is writable");
  }
  if (chmod(path.c_str(), S_IRUSR | S_IWUSR) != 0) {
    throw plexus::Error("cannot set mode 0600 on key file " + path + ": " + std::strerror(errno),
                        "write key files on a file system that supports permissions");
  }
}

std::string read_key_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw plexus::Error("cannot open key file " + path, "check the path in coupling.security");
  std::string line, key;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!key.empty()) {
      throw plexus::Error("key file " + path + " holds more than one key line",
                          "keep one Z85 key per file; comment other lines with '#'");
    }
    key = line;
  }
  if (!is_z85_key(key)) {
    throw plexus::Error("key file " + path + " does not hold a 40-character Z85 key",
                        "write it with plexus' key generator (transport::write_key_file)");
  }
  return key;
}

}  // namespace plexus::transport

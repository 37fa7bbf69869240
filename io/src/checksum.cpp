#include <plexus/io/checksum.hpp>

#include <plexus/common/error.hpp>

#include <sodium.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace plexus::io {

namespace {

std::string hex(const unsigned char* digest) {
  static constexpr char digits[] = "0123456789abcdef";
  std::string text(2 * crypto_hash_sha256_BYTES, '0');
  for (std::size_t i = 0; i < crypto_hash_sha256_BYTES; ++i) {
    text[2 * i] = digits[digest[i] >> 4];
    text[2 * i + 1] = digits[digest[i] & 15];
  }
  return text;
}

void ready() {
  if (sodium_init() < 0) throw Error("libsodium cannot be initialised", "check the installation of libsodium23");
}

}  // namespace

std::string sha256_hex(std::span<const std::byte> bytes) {
  ready();
  unsigned char digest[crypto_hash_sha256_BYTES];
  crypto_hash_sha256(digest, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
  return hex(digest);
}

std::string sha256_file(const std::filesystem::path& path) {
  ready();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path.string() + ": " + std::strerror(errno), "check that the file exists");
  crypto_hash_sha256_state state;
  crypto_hash_sha256_init(&state);
  std::array<char, 1 << 16> buffer;
  while (in) {
    in.read(buffer.data(), buffer.size());
    crypto_hash_sha256_update(&state, reinterpret_cast<const unsigned char*>(buffer.data()),
                              static_cast<unsigned long long>(in.gcount()));
  }
  if (in.bad()) throw Error("cannot read " + path.string() + " to the end", "the file system may be damaged");
  unsigned char digest[crypto_hash_sha256_BYTES];
  crypto_hash_sha256_final(&state, digest);
  return hex(digest);
}

std::string scene_sha256(const std::filesystem::path& scene, const std::vector<std::string>& attached) {
  if (attached.empty()) return sha256_file(scene);
  std::string lines = sha256_file(scene) + "  scene.toml\n";
  for (const auto& name : attached) lines += sha256_file(scene.parent_path() / name) + "  " + name + "\n";
  return sha256_hex(std::as_bytes(std::span<const char>(lines.data(), lines.size())));
}

}  // namespace plexus::io

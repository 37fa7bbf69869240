// SHA-256 (FIPS 180-4) of files, as lower-case hex: the same text `sha256sum FILE` prints, so a
// checkpoint's manifest can be checked by hand. libsodium's crypto_hash_sha256 (Debian
// libsodium-dev, which libzmq3-dev already brings for CURVE).
#pragma once
#include <filesystem>
#include <span>
#include <string>

namespace plexus::io {

std::string sha256_hex(std::span<const std::byte> bytes);
// Throws plexus::Error naming the file if it cannot be read.
std::string sha256_file(const std::filesystem::path& path);

}  // namespace plexus::io

// SHA-256 (FIPS 180-4) of files, as lower-case hex: the same text `sha256sum FILE` prints, so a
// checkpoint's manifest can be checked by hand. libsodium's crypto_hash_sha256 (Debian
// libsodium-dev, which libzmq3-dev already brings for CURVE).
#pragma once
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace plexus::io {

std::string sha256_hex(std::span<const std::byte> bytes);
// Throws plexus::Error naming the file if it cannot be read.
std::string sha256_file(const std::filesystem::path& path);
// The fingerprint of a scene for its checkpoints (docs/output.md, "Checkpoints"): the SHA-256 of the
// scene file when it reads no other file; else the SHA-256 of the lines "<SHA-256>  <name>\n" (as
// sha256sum prints them) of the scene file, named scene.toml, and of each file it reads, named by
// its path relative to the scene (`attached`, in the order given), so that a changed geometry
// image is a changed scene.
std::string scene_sha256(const std::filesystem::path& scene, const std::vector<std::string>& attached);

}  // namespace plexus::io

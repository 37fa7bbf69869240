// CURVE keys (RFC 26/CurveZMQ) as Z85 text: 40 characters for a 32-byte key.
#pragma once
#include <string>
#include <vector>

namespace plexus::transport {

struct CurveKeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters
};

// A new key pair (zmq_curve_keypair); throws plexus::Error if libzmq lacks CURVE.
CurveKeyPair generate_curve_keypair();

// Key files hold one Z85 key on one line; lines starting with '#' are comments.
// write_key_file creates the file with mode 0600 (secret keys must not be world-readable).
void write_key_file(const std::string& path, const std::string& key_z85, const std::string& comment);
// Reads and validates a key file; throws plexus::Error naming the file and the problem.
std::string read_key_file(const std::string& path);
// True for 40 characters that decode as Z85.
bool is_z85_key(const std::string& key);

// The coupler (server) side: its key pair and the allow-list of participants' public keys.
struct CurveServer {
  CurveKeyPair keys;
  std::vector<std::string> allowed_clients;  // Z85 public keys
};

// A participant (client) side: its key pair and the coupler's public key.
struct CurveClient {
  CurveKeyPair keys;
  std::string server_public_key;
};

}  // namespace plexus::transport

#include "plexus/participant/command_line.hpp"

#include <CLI/CLI.hpp>

#include <sstream>

#include "plexus/transport/curve.hpp"

namespace plexus::participant {
namespace {

std::chrono::milliseconds from_seconds(double s) { return std::chrono::milliseconds(static_cast<long>(s * 1000)); }
std::string seconds_text(std::chrono::milliseconds ms) {
  std::ostringstream s;
  s << ms.count() / 1000.0;
  return s.str();
}

std::string read_key(const std::string& option, const std::string& path) {
  try {
    return transport::read_key_file(path);
  } catch (const Error& e) {
    throw CLI::ValidationError(option, std::string(e.what()) +
                                           "\n  fix: give a key file written by plexus (one Z85 key of 40 "
                                           "characters), the public key next to the secret one as FILE.pub");
  }
}

}  // namespace

void add_command_line(CLI::App& app, std::string& endpoint, Options& options) {
  app.add_option("--connect", endpoint, "the coupler's endpoint, e.g. tcp://head:5555")->required();
  app.add_option_function<double>(
         "--heartbeat", [&options](double s) { options.heartbeat = from_seconds(s); },
         "heartbeat interval in s (a peer silent for 3 is lost)")
      ->default_str(seconds_text(options.heartbeat))
      ->check(CLI::PositiveNumber);
  app.add_option_function<double>(
         "--connect-timeout", [&options](double s) { options.connect_timeout = from_seconds(s); },
         "s to wait for the coupler's WELCOME")
      ->default_str(seconds_text(options.connect_timeout))
      ->check(CLI::PositiveNumber);
  auto* key = app.add_option_function<std::string>(
      "--curve-key",
      [&options](const std::string& path) {
        if (!options.curve) options.curve.emplace();
        options.curve->keys.secret_key = read_key("--curve-key", path);
        options.curve->keys.public_key = read_key("--curve-key", path + ".pub");
      },
      "this participant's CURVE secret key file (its public key in FILE.pub)");
  auto* server = app.add_option_function<std::string>(
      "--server-key",
      [&options](const std::string& path) {
        if (!options.curve) options.curve.emplace();
        options.curve->server_public_key = read_key("--server-key", path);
      },
      "the coupler's CURVE public key file (coupling.server_key + \".pub\")");
  key->needs(server);
  server->needs(key);
}

}  // namespace plexus::participant

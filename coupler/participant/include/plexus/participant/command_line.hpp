// The command line every plexus participant shares, so plexus-fluid, plexus-membrane and any
// other solver accept the same options (docs/conformance.md, "Running it against your own solver"):
//   --connect ENDPOINT        the coupler's endpoint (required)
//   --heartbeat S             heartbeat interval (a peer silent for 3 is lost)
//   --connect-timeout S       how long to wait for the coupler's WELCOME
//   --curve-key FILE          this participant's CURVE secret key; its public key is FILE.pub
//                             (the layout plexus-coupler reads its server key in)
//   --server-key FILE.pub     the coupler's CURVE public key (with --curve-key)
#pragma once
#include <string>

#include "plexus/participant/participant.hpp"

namespace CLI {
class App;
}

namespace plexus::participant {

// Adds the options to `app`; parsing fills `endpoint` and `options` (options.curve when
// --curve-key and --server-key are given). A key file that is missing or not a Z85 key is a
// parse error naming the file.
void add_command_line(CLI::App& app, std::string& endpoint, Options& options);

}  // namespace plexus::participant

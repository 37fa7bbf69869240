// The named conformance cases (docs/conformance.md): plexus-conform plays the coupler against a
// participant program, or a participant against a coupler program.
#pragma once
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace plexus::conform {

struct Target {
  std::filesystem::path program;  // the program under test
  std::filesystem::path scene;    // participant mode: the scene whose part goes into WELCOME
  std::string role;               // participant mode: "fluid" or "membrane/0"
  std::filesystem::path work;     // scratch directory of this case (sockets, logs, run directory)
};

// Runs the case; throws Fail with the reason. Returns false for a case that does not apply.
using Case = std::function<bool(const Target&)>;
struct NamedCase {
  std::string name;
  Case run;
};

std::vector<NamedCase> participant_cases();  // the tool is the coupler
std::vector<NamedCase> coupler_cases();      // the tool is the fluid participant

}  // namespace plexus::conform

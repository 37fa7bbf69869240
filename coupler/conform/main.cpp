// plexus-conform: judges an implementation of the coupling protocol (docs/protocol.md) by
// playing its other side and running named cases (docs/conformance.md).
//   plexus-conform participant --program build/bin/plexus-fluid --scene configs/channel_poiseuille.toml --case all
//   plexus-conform coupler --program build/bin/plexus-coupler --case peer-frozen
// Prints PASS, FAIL or SKIP (the case does not apply to that side) with the reason per case;
// exits 1 if any case failed.
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <iostream>

#include "cases.hpp"
#include "wire.hpp"

namespace fs = std::filesystem;
using namespace plexus::conform;

int main(int argc, char** argv) {
  CLI::App app{"plexus-conform: conformance cases of the plexus coupling protocol"};
  app.require_subcommand(1);
  Target target;
  std::string name = "all";
  auto* participant = app.add_subcommand("participant", "play the coupler against a participant program");
  participant->add_option("--program", target.program, "the participant program")->required()->check(CLI::ExistingFile);
  participant->add_option("--scene", target.scene, "scene whose part is sent in WELCOME")->required()->check(CLI::ExistingFile);
  participant->add_option("--role", target.role, "the role the program says HELLO with")->default_val("fluid");
  participant->add_option("--case", name, "a case name, or all")->capture_default_str();
  auto* coupler = app.add_subcommand("coupler", "play the fluid participant against a coupler program");
  coupler->add_option("--program", target.program, "the coupler program")->required()->check(CLI::ExistingFile);
  coupler->add_option("--case", name, "a case name, or all")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  target.program = fs::absolute(target.program);
  if (!target.scene.empty()) target.scene = fs::absolute(target.scene);
  const auto cases = *participant ? participant_cases() : coupler_cases();
  const fs::path root = fs::temp_directory_path() / ("plexus-conform-" + std::to_string(::getpid()));
  int failed = 0, ran = 0;
  for (const auto& c : cases) {
    if (name != "all" && name != c.name) continue;
    ++ran;
    target.work = root / c.name;
    fs::create_directories(target.work);
    try {
      if (c.run(target))
        std::cout << "PASS " << c.name << "\n";
      else
        std::cout << "SKIP " << c.name << ": does not apply to this side\n";
    } catch (const std::exception& e) {
      ++failed;
      std::cout << "FAIL " << c.name << ": " << e.what() << " (log: " << (target.work / "program.log").string() << ")\n";
    }
    std::cout << std::flush;
  }
  if (ran == 0) {
    std::cerr << "plexus-conform: no case named '" << name << "'; cases are:";
    for (const auto& c : cases) std::cerr << " " << c.name;
    std::cerr << " (or all)\n";
    return 2;
  }
  if (failed == 0) fs::remove_all(root);
  return failed == 0 ? 0 : 1;
}

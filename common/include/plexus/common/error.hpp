// Errors that say what went wrong, where, and how to fix it.
#pragma once
#include <stdexcept>
#include <string>

namespace plexus {

// Every error plexus raises for bad input carries the cause (what()) and the fix.
class Error : public std::runtime_error {
 public:
  Error(const std::string& cause, std::string fix)
      : std::runtime_error(cause), fix_(std::move(fix)) {}
  const std::string& fix() const { return fix_; }
  // "cause\n  fix: ..." as printed by the programs before exiting non-zero.
  std::string message() const { return fix_.empty() ? what() : std::string(what()) + "\n  fix: " + fix_; }

 private:
  std::string fix_;
};

// A scene file that cannot be accepted; key is the dotted TOML path ("fluid.viscosity").
class ConfigError : public Error {
 public:
  ConfigError(std::string key, const std::string& cause, std::string fix)
      : Error(key + ": " + cause, std::move(fix)), key_(std::move(key)) {}
  const std::string& key() const { return key_; }

 private:
  std::string key_;
};

}  // namespace plexus

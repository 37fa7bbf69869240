// The io tests' way of checking what a refused call says.
#pragma once
#include <plexus/common/error.hpp>

#include <functional>
#include <string>

namespace plexus::io::test {

// The message of the plexus::Error that `action` throws, or "no plexus::Error".
inline std::string error_message(const std::function<void()>& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.message();
  }
  return "no plexus::Error";
}

}  // namespace plexus::io::test

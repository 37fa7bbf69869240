// Entry checks (docs/protocol.md 6.1): every number that enters a process is checked where it
// enters, before it is used or forwarded: finite, in range, and of the length announced. A
// violation is answered with ERROR (fault `bad_value`, or `field_mismatch` for a length) naming the
// sender, the step, the field and the index, so that a NaN sent by one participant is blamed on it
// and not on the participant that would later trip over it ("a membrane node left the fluid").
//
// The value checks are shared by the coupler and the C++ participants (plexus-fluid,
// plexus-membrane); EntryChecks is the coupler's use of them on the data it forwards.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plexus/protocol/messages.hpp"
#include "plexus/transport/endpoint.hpp"

namespace plexus::coupler {

// The fault name of a refused number in ERROR (docs/protocol.md 6).
inline constexpr std::string_view bad_value_fault = "bad_value";

// A refused number: which field, which index, its value and what was expected.
struct BadValue {
  std::string field;     // "velocities", "dt", "node_count"
  std::size_t index = 0;  // index into the flat array (x0 y0 z0 x1 ...); 0 for a scalar
  unsigned components = 1;  // 3 for node vectors: the index then names a node and an axis
  double value = 0;
  std::string expected;  // "finite", "|u| <= 1 lattice spacing per step (0.05 m/s)"
  // "velocities[37] (node 12, y) = nan" or "dt = -1e-07"
  std::string where() const;
};

// A number for these messages: 6 significant digits ("1e-07", "nan").
std::string number_text(double v);

// The first non-finite value of `values`, or with `bound` the first tuple of `components` values
// whose Euclidean norm exceeds it (`bound_text` says what the bound is, for the message).
std::optional<BadValue> first_bad_value(std::string_view field, std::span<const double> values,
                                        unsigned components = 3,
                                        double bound = std::numeric_limits<double>::infinity(),
                                        const std::string& bound_text = {});
// A time step: finite, positive and normal (no 0, no denormal such as 5e-324).
std::optional<BadValue> bad_time_step(std::string_view field, double dt);
// A time: finite.
std::optional<BadValue> bad_time(std::string_view field, double t);

// The ERROR for a refused number in `refused` (a message from `sender`), said by `refuser`.
protocol::ErrorReport value_error(const BadValue& bad, const protocol::Message& refused, const std::string& refuser,
                                  const std::string& sender);
// The ERROR for an array of another length than announced.
protocol::ErrorReport length_error(const protocol::Message& refused, const std::string& field, std::size_t announced,
                                   std::size_t got, const std::string& refuser, const std::string& sender);

// The coupler's entry checks of what it forwards. Each check answers the sender with ERROR and
// throws RunFault naming it, the step, the field and the index.
class EntryChecks {
 public:
  explicit EntryChecks(transport::Endpoint& endpoint) : endpoint_(endpoint) {}
  // CONFIG of `role`: node_count >= 0 (> 0 for a membrane); dt_max finite, >= 0 and normal when
  // not 0 (> 0 for the fluid, whose dt is the coupling step). Remembers the node count.
  void config(const std::string& role, const protocol::ConfigAccepted& config);
  // POSITIONS_FORCES from membrane `from`, or VELOCITIES from the fluid for `nodes_of` (the
  // origin membrane), of step n at time t: header time finite and within dt/2 of t; each array
  // finite and of the node count `nodes_of` announced in CONFIG.
  void node_data(const std::string& from, const protocol::Message& m, const std::string& nodes_of, double t);
  // CHECKPOINT_DONE of `from`: the files it lists, each a plain file name (docs/protocol.md 4.3)
  // of a file in `directory`.
  std::vector<std::string> checkpoint_files(const std::string& from, const protocol::Message& done,
                                            const std::filesystem::path& directory);

 private:
  [[noreturn]] void refuse(const std::string& from, const protocol::Message& m, const protocol::ErrorReport& report,
                           const std::string& fix);
  transport::Endpoint& endpoint_;
  std::map<std::string, std::int64_t> node_counts_;
};

}  // namespace plexus::coupler

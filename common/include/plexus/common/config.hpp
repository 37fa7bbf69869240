// Strict reading of TOML scene files: every key is either consumed or refused.
//
// ConfigNode wraps one TOML table with its dotted path. Reading a key marks it used;
// finish() refuses every key that was never read ("unknown key cells.radius; known keys: ...").
// Dimensional values are strings with units ("60 um/s") and are checked against the
// dimension the key expects.
#pragma once
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "plexus/common/error.hpp"
#include "plexus/common/units.hpp"

namespace plexus {

class ConfigNode {
 public:
  ConfigNode(const toml::table& table, std::string path);

  const std::string& path() const { return path_; }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const std::string& key) const;
  bool has_string(const std::string& key) const;  // present and a TOML string (e.g. "auto" for a count)
  std::vector<std::string> keys() const;  // all keys of this table, read or not

  // Quantities: "<number> <unit>" strings of the expected dimension, returned in SI.
  double quantity(const std::string& key, Dimension expected);
  std::optional<double> optional_quantity(const std::string& key, Dimension expected);
  double quantity_or(const std::string& key, Dimension expected, double fallback_si);
  std::vector<double> quantity_array(const std::string& key, Dimension expected, std::size_t n);

  // Pure numbers (refused if given with a unit); min/max are inclusive bounds checked here.
  double number(const std::string& key);
  double number_or(const std::string& key, double fallback);
  std::int64_t integer(const std::string& key);
  std::int64_t integer_or(const std::string& key, std::int64_t fallback);
  bool boolean_or(const std::string& key, bool fallback);
  std::string string(const std::string& key);
  std::string string_or(const std::string& key, std::string fallback);
  std::vector<std::string> string_array_or(const std::string& key, std::vector<std::string> fallback);
  // One of the listed words; the error lists them.
  std::string choice(const std::string& key, const std::vector<std::string>& options);
  std::string choice_or(const std::string& key, const std::vector<std::string>& options, std::string fallback);

  // Sub-tables and arrays of tables.
  ConfigNode table(const std::string& key);
  std::optional<ConfigNode> optional_table(const std::string& key);
  std::vector<ConfigNode> table_array(const std::string& key);

  // Refuse unread keys here (not recursive: each child node calls its own finish()).
  void finish() const;

  // Throw a ConfigError for one of this node's keys.
  [[noreturn]] void fail(const std::string& key, const std::string& cause, const std::string& fix) const;
  // Refuse a value outside [lo, hi] (SI or pure number as read).
  void require_range(const std::string& key, double value, double lo, double hi, const std::string& fix) const;

 private:
  const toml::node& get(const std::string& key);  // marks used; refuses missing keys
  const toml::node* find(const std::string& key);  // marks used; nullptr if missing
  double parse_quantity_node(const std::string& key, const toml::node& n, Dimension expected) const;

  const toml::table* table_;
  std::string path_;
  std::shared_ptr<std::set<std::string>> used_;
};

// Parse a whole file; syntax errors name the line and column. The root node has path "".
struct ConfigDocument {
  toml::table root;
  std::string source;  // file name for messages
};
ConfigDocument load_config_file(const std::string& path);
ConfigDocument load_config_string(const std::string& text, const std::string& source = "<string>");

}  // namespace plexus

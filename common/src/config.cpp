#include "plexus/common/config.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

namespace plexus {

ConfigNode::ConfigNode(const toml::table& table, std::string path)
    : table_(&table), path_(std::move(path)), used_(std::make_shared<std::set<std::string>>()) {}

bool ConfigNode::has(const std::string& key) const { return table_->contains(key); }

bool ConfigNode::has_string(const std::string& key) const {
  const toml::node* n = table_->get(key);
  return n && n->is_string();
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : *table_) out.emplace_back(k.str());
  return out;
}

void ConfigNode::fail(const std::string& key, const std::string& cause, const std::string& fix) const {
  throw ConfigError(key_path(key), cause, fix);
}

const toml::node* ConfigNode::find(const std::string& key) {
  const toml::node* n = table_->get(key);
  if (n) used_->insert(key);
  return n;
}

const toml::node& ConfigNode::get(const std::string& key) {
  const toml::node* n = find(key);
  if (!n) fail(key, "missing required key", "add '" + key + " = ...' to [" + (path_.empty() ? "top level" : path_) + "]");
  return *n;
}

double ConfigNode::parse_quantity_node(const std::string& key, const toml::node& n, Dimension expected) const {
  if (n.is_number()) {
    if (expected == dim::none) return n.value<double>().value();
    fail(key, "a number without a unit", "write it as a string with its unit, e.g. " + key + " = \"" +
                                              std::to_string(n.value<double>().value()) + " <unit>\" where the unit is " +
                                              describe(expected));
  }
  if (n.is_table())
    fail(key, "a table where a quantity was expected",
         "write quantities as one string, e.g. \"60 um/s\" (the { value, unit } form is not accepted)");
  if (!n.is_string()) fail(key, "not a quantity", "write a string like \"60 um/s\"");
  Quantity q;
  try {
    q = parse_quantity(*n.value<std::string>());
  } catch (const Error& e) {
    fail(key, e.what(), e.fix());
  }
  if (!(q.dim == expected))
    fail(key, "wrong unit: expected " + describe(expected) + ", got '" + *n.value<std::string>() + "' which is " +
                  describe(q.dim),
         "give " + key + " in a unit of " + describe(expected));
  return q.si;
}

double ConfigNode::quantity(const std::string& key, Dimension expected) {
  return parse_quantity_node(key, get(key), expected);
}

std::optional<double> ConfigNode::optional_quantity(const std::string& key, Dimension expected) {
  const toml::node* n = find(key);
  if (!n) return std::nullopt;
  return parse_quantity_node(key, *n, expected);
}

double ConfigNode::quantity_or(const std::string& key, Dimension expected, double fallback_si) {
  return optional_quantity(key, expected).value_or(fallback_si);
}

std::vector<double> ConfigNode::quantity_array(const std::string& key, Dimension expected, std::size_t n) {
  const toml::node& node = get(key);
  const toml::array* a = node.as_array();
  if (!a || (n != 0 && a->size() != n))
    fail(key, n ? "expected an array of " + std::to_string(n) + " quantities" : std::string("expected an array of quantities"),
         "write e.g. " + key + " = [\"10 um\", \"20 um\", \"5 um\"]");
  std::vector<double> out;
  for (std::size_t i = 0; i < a->size(); ++i)
    out.push_back(parse_quantity_node(key + "[" + std::to_string(i) + "]", *a->get(i), expected));
  return out;
}

double ConfigNode::number(const std::string& key) {
  const toml::node& n = get(key);
  if (n.is_string()) fail(key, "a string where a pure number was expected", "write it without quotes and without a unit");
  if (!n.is_number()) fail(key, "not a number", "write a number, e.g. " + key + " = 1.0");
  return n.value<double>().value();
}

double ConfigNode::number_or(const std::string& key, double fallback) { return has(key) ? number(key) : fallback; }

std::int64_t ConfigNode::integer(const std::string& key) {
  const toml::node& n = get(key);
  if (!n.is_integer()) fail(key, "not an integer", "write a whole number without quotes, e.g. " + key + " = 10");
  return n.value<std::int64_t>().value();
}

std::int64_t ConfigNode::integer_or(const std::string& key, std::int64_t fallback) {
  return has(key) ? integer(key) : fallback;
}

bool ConfigNode::boolean_or(const std::string& key, bool fallback) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  if (!n->is_boolean()) fail(key, "not a boolean", "write true or false");
  return n->value<bool>().value();
}

std::string ConfigNode::string(const std::string& key) {
  const toml::node& n = get(key);
  if (!n.is_string()) fail(key, "not a string", "write it in double quotes");
  return *n.value<std::string>();
}

std::string ConfigNode::string_or(const std::string& key, std::string fallback) {
  return has(key) ? string(key) : fallback;
}

std::vector<std::string> ConfigNode::string_array_or(const std::string& key, std::vector<std::string> fallback) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a) fail(key, "not an array of strings", "write e.g. " + key + " = [\"velocity\", \"pressure\"]");
  std::vector<std::string> out;
  for (const auto& e : *a) {
    if (!e.is_string()) fail(key, "not an array of strings", "quote every entry");
    out.push_back(*e.value<std::string>());
  }
  return out;
}

static std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + ("\"" + x + "\"");
  return s;
}

std::string ConfigNode::choice(const std::string& key, const std::vector<std::string>& options) {
  std::string v = string(key);
  for (const auto& o : options)
    if (o == v) return v;
  fail(key, "unknown value \"" + v + "\"", "use one of " + join(options));
}

std::string ConfigNode::choice_or(const std::string& key, const std::vector<std::string>& options, std::string fallback) {
  return has(key) ? choice(key, options) : fallback;
}

ConfigNode ConfigNode::table(const std::string& key) {
  const toml::node& n = get(key);
  if (!n.is_table()) fail(key, "not a table", "write it as a [" + key_path(key) + "] section");
  return ConfigNode(*n.as_table(), key_path(key));
}

std::optional<ConfigNode> ConfigNode::optional_table(const std::string& key) {
  if (!has(key)) return std::nullopt;
  return table(key);
}

std::vector<ConfigNode> ConfigNode::table_array(const std::string& key) {
  std::vector<ConfigNode> out;
  const toml::node* n = find(key);
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a || !a->is_array_of_tables())
    fail(key, "not an array of tables", "write each entry as a [[" + key_path(key) + "]] section");
  for (std::size_t i = 0; i < a->size(); ++i)
    out.emplace_back(*a->get(i)->as_table(), key_path(key) + "[" + std::to_string(i) + "]");
  return out;
}

void ConfigNode::finish() const {
  for (const auto& k : keys()) {
    if (!used_->count(k)) {
      std::string others;
      for (const auto& u : *used_) others += (others.empty() ? "" : ", ") + u;
      fail(k, "unknown key", others.empty() ? "remove it (this section reads no keys here)"
                                            : "remove it or check its spelling; keys read here: " + others);
    }
  }
}

void ConfigNode::require_range(const std::string& key, double value, double lo, double hi, const std::string& fix) const {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream s;
    s << "value " << value << " is outside the allowed range [" << lo << ", " << hi << "]";
    fail(key, s.str(), fix);
  }
}

static ConfigDocument parse(const std::string& text, const std::string& source) {
  try {
    return {toml::parse(text, source), source};
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ":" << e.source().begin.line << ":" << e.source().begin.column << ": TOML syntax error: "
      << e.description();
    throw Error(s.str(), "fix the TOML syntax at that line (see https://toml.io)");
  }
}

ConfigDocument load_config_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot open scene file '" + path + "'", "check the path; scenes live in configs/");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

ConfigDocument load_config_string(const std::string& text, const std::string& source) { return parse(text, source); }

}  // namespace plexus

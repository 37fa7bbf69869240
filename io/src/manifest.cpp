#include <plexus/io/manifest.hpp>

#include <plexus/common/error.hpp>
#include <plexus/io/checkpoint.hpp>
#include <plexus/io/checksum.hpp>
#include <plexus/io/files.hpp>
#include <plexus/io/names.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

namespace plexus::io {

namespace fs = std::filesystem;

namespace {

// Steps are counted in int64 and times computed as step * dt in double: beyond 2^53 steps the
// time no longer names one step.
constexpr std::int64_t max_step = std::int64_t{1} << 53;
constexpr const char* format_line = "plexus checkpoint manifest 1";
const std::string restart_fix =
    "restart from an intact checkpoint: point checkpoints/latest at an earlier step_<n> directory, or start the "
    "run again";

std::string real_text(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

[[noreturn]] void bad_line(const fs::path& file, std::size_t line, const std::string& text, const std::string& why) {
  throw Error(file.string() + " line " + std::to_string(line) + " ('" + text.substr(0, 120) + "'): " + why,
              restart_fix);
}

std::int64_t parse_integer(const fs::path& file, std::size_t line, const std::string& text, const std::string& v) {
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), value);
  if (ec != std::errc() || end != v.data() + v.size()) bad_line(file, line, text, "'" + v + "' is not an integer");
  return value;
}

double parse_real(const fs::path& file, std::size_t line, const std::string& text, const std::string& v) {
  double value = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), value);
  if (ec != std::errc() || end != v.data() + v.size()) bad_line(file, line, text, "'" + v + "' is not a number");
  return value;
}

bool is_sha256(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

}  // namespace

std::string checkpoint_directory_name(std::uint64_t step) {
  char name[32];
  std::snprintf(name, sizeof name, "step_%010llu", static_cast<unsigned long long>(step));
  return name;
}

void write_checkpoint_manifest(const fs::path& dir, CheckpointManifest m) {
  std::ostringstream text;
  text << format_line << "\n"
       << "# docs/output.md, \"Checkpoints\": check a file with sha256sum FILE\n"
       << "step " << m.step << "\n"
       << "time " << real_text(m.time) << "\n"
       << "dt " << real_text(m.dt) << "\n"
       << "scene_sha256 " << m.scene_sha256 << "\n";
  std::set<std::string> seen;
  for (auto& e : m.files) {
    const fs::path path = inside(dir, e.file, false, e.role, "checkpoint file");
    if (!seen.insert(e.file).second)
      throw Error(e.role + " listed the checkpoint file '" + e.file + "' that another participant listed too",
                  "give each participant's checkpoint file a name of its own (e.g. membrane_<i>.h5)");
    e.sha256 = sha256_file(path);
    text << "file " << e.role << " " << e.file << " " << e.sha256 << "\n";
  }
  write_file_atomically(dir / manifest_file_name, text.str());
}

CheckpointManifest read_checkpoint_manifest(const fs::path& dir) {
  const fs::path file = dir / manifest_file_name;
  std::ifstream in(file);
  if (!in)
    throw Error("the checkpoint " + dir.string() + " has no " + manifest_file_name +
                    ": it is incomplete (the coupler writes the manifest last) or older than plexus protocol 1.2",
                restart_fix);
  CheckpointManifest m;
  std::set<std::string> keys;
  std::string text;
  for (std::size_t line = 1; std::getline(in, text); ++line) {
    if (line == 1) {
      if (text != format_line) bad_line(file, line, text, std::string("expected '") + format_line + "'");
      continue;
    }
    if (text.empty() || text[0] == '#') continue;
    std::istringstream words(text);
    std::vector<std::string> w;
    for (std::string word; words >> word;) w.push_back(word);
    const std::string& key = w.front();
    const std::size_t arity = key == "file" ? 4 : 2;
    if (w.size() != arity) bad_line(file, line, text, "expected " + std::to_string(arity) + " words");
    if (key != "file" && !keys.insert(key).second) bad_line(file, line, text, "'" + key + "' is given twice");
    if (key == "step") m.step = parse_integer(file, line, text, w[1]);
    else if (key == "time") m.time = parse_real(file, line, text, w[1]);
    else if (key == "dt") m.dt = parse_real(file, line, text, w[1]);
    else if (key == "scene_sha256") m.scene_sha256 = w[1];
    else if (key == "file") {
      if (!is_sha256(w[3])) bad_line(file, line, text, "'" + w[3] + "' is not a SHA-256 (64 hex digits)");
      m.files.push_back({w[1], w[2], w[3]});
    } else
      bad_line(file, line, text, "unknown key '" + key + "'");
  }
  if (keys.empty() && m.files.empty()) throw Error(file.string() + " is empty", restart_fix);
  for (const char* key : {"step", "time", "dt", "scene_sha256"})
    if (!keys.count(key)) throw Error(file.string() + " has no '" + key + "' line", restart_fix);
  return m;
}

VerifiedCheckpoint verify_checkpoint(const fs::path& run_directory, const RestartExpectations& expected) {
  const fs::path checkpoints = run_directory / "checkpoints";
  const fs::path latest = checkpoints / "latest";
  std::ifstream in(latest);
  std::string name;
  if (!in || !std::getline(in, name))
    throw Error("no checkpoint to restart from (" + latest.string() + " is missing or empty)",
                "the run must have written a checkpoint ([checkpoint] interval in the scene)");
  // docs/protocol.md 4.3: `latest` holds the plain name of a step_<n> directory inside checkpoints/.
  if (const std::string why = why_not_plain(name, false); !why.empty())
    throw Error(latest.string() + " holds the checkpoint name '" + name.substr(0, 200) + "', which " + why,
                "write the name of a checkpoint directory inside checkpoints/ (e.g. step_0000000100) into it");
  const fs::path dir = inside(checkpoints, name, false, latest.string(), "checkpoint name");
  const bool numbered = name.size() > 5 && name.rfind("step_", 0) == 0 &&
                        std::all_of(name.begin() + 5, name.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!numbered)
    throw Error(latest.string() + " names '" + name + "', not a checkpoint directory step_<n>", restart_fix);
  if (!fs::is_directory(dir)) throw Error(latest.string() + " names " + dir.string() + ", which is no directory", restart_fix);

  const CheckpointManifest m = read_checkpoint_manifest(dir);
  const std::string where = "the checkpoint " + dir.string();
  if (m.step < 0 || m.step > max_step)
    throw Error(where + " is of step " + std::to_string(m.step) + ", outside 0 to 2^53", restart_fix);
  if (name != checkpoint_directory_name(static_cast<std::uint64_t>(m.step)))
    throw Error(where + ": its manifest says step " + std::to_string(m.step) + ", its directory name " + name,
                restart_fix);
  if (!std::isfinite(m.dt) || !std::isnormal(m.dt) || m.dt <= 0)
    throw Error(where + " has dt = " + real_text(m.dt) + " s, not a finite positive (normal) number", restart_fix);
  if (!std::isfinite(m.time) || m.time < 0 ||
      std::abs(m.time - static_cast<double>(m.step) * m.dt) > 1e-12 * std::max(1.0, std::abs(m.time)))
    throw Error(where + " has time " + real_text(m.time) + " s, but step " + std::to_string(m.step) + " x dt " +
                    real_text(m.dt) + " s = " + real_text(static_cast<double>(m.step) * m.dt) + " s",
                restart_fix);
  if (expected.last_step && m.step > *expected.last_step)
    throw Error(where + " is of step " + std::to_string(m.step) + ", after the run's last step " +
                    std::to_string(*expected.last_step),
                restart_fix);
  if (expected.end_time && m.time > *expected.end_time * (1 + 1e-12))
    throw Error(where + " is at t = " + real_text(m.time) + " s, after the run's end " +
                    real_text(*expected.end_time) + " s",
                restart_fix);
  if (!expected.scene_sha256.empty() && m.scene_sha256 != expected.scene_sha256)
    throw Error(where + " was taken with another scene (SHA-256 " + m.scene_sha256.substr(0, 16) +
                    "..., the run's scene.toml and the files it reads have " + expected.scene_sha256.substr(0, 16) +
                    "...)",
                "restart with the scene.toml and the files it reads (geometry image, meshes) the run was started "
                "with (they are in the run directory)");

  std::vector<std::string> roles{"coupler"};
  roles.insert(roles.end(), expected.roles.begin(), expected.roles.end());
  for (const auto& role : roles)
    if (std::none_of(m.files.begin(), m.files.end(), [&](const ManifestEntry& e) { return e.role == role; }))
      throw Error(where + " has no file of " + role + " in its manifest", restart_fix);
  for (const auto& e : m.files) {
    const fs::path path = inside(dir, e.file, false, dir.string() + "/" + manifest_file_name, "checkpoint file");
    if (!fs::is_regular_file(path)) throw Error(where + ": " + e.role + "'s file " + e.file + " is missing", restart_fix);
    const std::string actual = sha256_file(path);
    if (actual != e.sha256)
      throw Error(where + ": " + e.role + "'s file " + e.file + " was changed after it was written (SHA-256 " +
                      actual.substr(0, 16) + "..., the manifest says " + e.sha256.substr(0, 16) + "...)",
                  restart_fix);
  }
  // The steps agree: the manifest's, coupler.h5's and every participant's own record of its step.
  for (const auto& e : m.files) {
    if (fs::path(e.file).extension() != ".h5") continue;
    const fs::path path = dir / e.file;
    const CheckpointReader r(path);
    const auto disagree = [&](const std::string& what, const std::string& value, const std::string& manifest) {
      throw Error(where + ": " + e.role + "'s " + e.file + " holds " + what + " " + value + ", the manifest " +
                      manifest,
                  restart_fix);
    };
    if ((e.role == "coupler" || r.has_attribute("step")) && r.int64_attribute("step") != m.step)
      disagree("step", std::to_string(r.int64_attribute("step")), std::to_string(m.step));
    if (e.role == "coupler") {
      if (r.float64_attribute("dt") != m.dt) disagree("dt", real_text(r.float64_attribute("dt")), real_text(m.dt));
      if (r.float64_attribute("time") != m.time)
        disagree("time", real_text(r.float64_attribute("time")), real_text(m.time));
    }
    for (const auto& set : r.float64_datasets()) {
      const auto values = r.read_float64(set, r.shape(set));
      const auto bad = std::find_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); });
      if (bad != values.end())
        throw Error(where + ": " + e.role + "'s " + e.file + " holds " + real_text(*bad) + " in '" + set + "' at index " +
                        std::to_string(bad - values.begin()) + " (a checkpoint of a diverged run cannot be restarted)",
                    "restart from an earlier checkpoint, taken before the values became non-finite");
    }
  }
  return {dir, m.step, m.time, m.dt};
}

}  // namespace plexus::io

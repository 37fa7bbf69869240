#include "plexus/coupler/scene.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <set>
#include <sstream>

namespace plexus::coupler {
namespace {

const std::set<std::string> fluid_sections{"domain", "geometry", "boundaries", "fluid"};
const std::set<std::string> membrane_sections{"membrane", "cells", "loads"};
const std::set<std::string> shared_sections{"output", "time", "contact"};
const std::set<std::string> coupler_sections{"scene", "time", "output", "checkpoint", "coupling", "contact"};
// [contact]: the fluid reads the wall keys (fluid/scene.hpp), the membrane the cell keys
// (membrane/scene.hpp); the section as a whole is checked here.
const std::set<std::string> contact_keys{"walls", "wall_range", "wall_strength", "wall_gap", "cells", "cell_range", "cell_strength"};

// An interval given as a time ("1 ms") or as a step count (every = 10), not both.
void interval(ConfigNode& node, double& seconds, std::int64_t& every) {
  if (node.has("interval") && node.has("every"))
    node.fail("every", "both interval and every are given", "keep one of them");
  seconds = node.quantity_or("interval", dim::time, 0.0);
  every = node.integer_or("every", 0);
  if (seconds < 0) node.fail("interval", "must be positive", "give e.g. interval = \"1 ms\"");
  if (every < 0) node.fail("every", "must be positive", "give e.g. every = 100");
}

}  // namespace

// "64 MiB" -> 67108864: a byte count with one of B, KiB, MiB, GiB, between 64 KiB and 4 GiB.
static std::size_t parse_frame_size(ConfigNode& c, const std::string& text) {
  std::istringstream in(text);
  double value = 0;
  std::string unit;
  const std::map<std::string, double> units{{"B", 1.0}, {"KiB", 1024.0}, {"MiB", 1048576.0}, {"GiB", 1073741824.0}};
  if (!(in >> value >> unit) || !units.count(unit) || !(in >> std::ws).eof())
    c.fail("max_frame", "\"" + text + "\" is not a size in B, KiB, MiB or GiB", "give e.g. max_frame = \"256 MiB\"");
  const double bytes = value * units.at(unit);
  if (!(bytes >= 65536.0 && bytes <= 4294967296.0))
    c.fail("max_frame", "\"" + text + "\" is outside 64 KiB to 4 GiB",
           "give the longest frame a participant sends: 24 bytes a membrane node (positions, forces and "
           "velocities are one frame each), e.g. \"256 MiB\"");
  return static_cast<std::size_t>(bytes);
}

CouplerScene read_coupler_scene(ConfigNode& root, const std::filesystem::path& scene_dir) {
  CouplerScene s;
  for (const auto& key : root.keys())
    if (!coupler_sections.count(key) && !fluid_sections.count(key) && !membrane_sections.count(key))
      root.fail(key, "unknown section",
                "remove it or check its spelling; sections are scene, time, output, checkpoint, coupling, "
                "contact, domain, geometry, boundaries, fluid, membrane, cells, loads");
  if (auto contact = root.optional_table("contact"))
    for (const auto& key : contact->keys())
      if (!contact_keys.count(key))
        contact->fail(key, "unknown key",
                      "remove it or check its spelling; keys of [contact] are walls, wall_range, wall_strength, "
                      "wall_gap, cells, cell_range, cell_strength");
  if (auto scene = root.optional_table("scene")) {
    s.name = scene->string_or("name", "");
    s.description = scene->string_or("description", "");
    scene->finish();
  }

  ConfigNode time = root.table("time");
  s.duration = time.optional_quantity("duration", dim::time);
  if (time.has("steps")) s.steps = time.integer("steps");
  if (s.duration.has_value() == s.steps.has_value())
    time.fail("duration", "give exactly one of duration and steps", "write duration = \"40 ms\" or steps = 1000");
  if (s.duration && !(*s.duration > 0)) time.fail("duration", "must be positive", "give e.g. duration = \"40 ms\"");
  if (s.steps && *s.steps <= 0) time.fail("steps", "must be positive", "give e.g. steps = 1000");
  time.finish();

  if (auto output = root.optional_table("output")) {
    interval(*output, s.output_interval, s.output_every);
    s.fluid_fields = output->string_array_or("fluid", {});
    for (const auto& f : s.fluid_fields)
      if (f != "velocity" && f != "pressure" && f != "solid")
        output->fail("fluid", "unknown field \"" + f + "\"", "choose among \"velocity\", \"pressure\", \"solid\"");
    s.cell_output = output->boolean_or("cells", false);
    if (output->has("times")) {
      s.output_times = output->quantity_array("times", dim::time, 0);
      for (std::size_t i = 0; i < s.output_times.size(); ++i) {
        const double t = s.output_times[i];
        if (t < 0 || (s.duration && t > *s.duration))
          output->fail("times", "time " + std::to_string(i) + " (" + std::to_string(t * 1e3) + " ms) is outside the run [0, " +
                                    (s.duration ? std::to_string(*s.duration * 1e3) + " ms]" : "end]"),
                       "list times between 0 and [time] duration");
        if (i > 0 && !(t > s.output_times[i - 1]))
          output->fail("times", "the times are not sorted: " + std::to_string(s.output_times[i - 1] * 1e3) +
                                    " ms is followed by " + std::to_string(t * 1e3) + " ms",
                       "list each time once, in increasing order, e.g. times = [\"0 ms\", \"8 ms\", \"18 ms\"]");
      }
    }
    if (s.output_interval == 0 && s.output_every == 0 && s.output_times.empty() &&
        (!s.fluid_fields.empty() || s.cell_output))
      output->fail("interval", "fields are asked for but no interval", "add interval = \"1 ms\" or every = 100");
    output->finish();
  }
  if (auto cp = root.optional_table("checkpoint")) {
    interval(*cp, s.checkpoint_interval, s.checkpoint_every);
    cp->finish();
  }
  if (auto c = root.optional_table("coupling")) {
    s.endpoint = c->string_or("endpoint", "");
    s.connect = c->string_or("connect", "");
    s.step_timeout = c->quantity_or("step_timeout", dim::time, s.step_timeout);
    s.connect_timeout = c->quantity_or("connect_timeout", dim::time, s.connect_timeout);
    s.heartbeat = c->quantity_or("heartbeat", dim::time, s.heartbeat);
    c->require_range("step_timeout", s.step_timeout, 0.1, 86400, "give e.g. step_timeout = \"60 s\"");
    c->require_range("connect_timeout", s.connect_timeout, 0.1, 3600, "give e.g. connect_timeout = \"30 s\"");
    c->require_range("heartbeat", s.heartbeat, 0.01, 60, "give e.g. heartbeat = \"1 s\"");
    if (c->has("max_frame")) s.max_frame_bytes = parse_frame_size(*c, c->string("max_frame"));
    if (c->has_string("exchange_interval")) {
      c->choice("exchange_interval", {"auto"});
      s.exchange_interval_auto = true;
    } else {
      s.exchange_interval = c->integer_or("exchange_interval", 1);
      c->require_range("exchange_interval", double(s.exchange_interval), 1, 1000,  // protocol::max_exchange_interval
                       "give the fluid steps per exchange with the membranes, e.g. exchange_interval = 4, or \"auto\"");
    }
    s.curve = c->boolean_or("curve", false);
    if (s.curve) {
      s.server_key = scene_dir / c->string("server_key");
      for (const auto& k : c->string_array_or("allowed_keys", {})) s.allowed_keys.push_back(scene_dir / k);
      if (s.allowed_keys.empty())
        c->fail("allowed_keys", "CURVE is on but no participant key is allowed",
                "list the participants' public key files, e.g. allowed_keys = [\"keys/fluid.pub\"]");
      if (c->has("fluid_key")) s.fluid_key = scene_dir / c->string("fluid_key");
      if (c->has("membrane_key")) s.membrane_key = scene_dir / c->string("membrane_key");
    }
    c->finish();
  }

  s.has_fluid = root.has("fluid");
  s.has_cells = root.has("cells");
  return s;
}

std::string participant_config(const toml::table& root, const std::string& role) {
  const auto& own = role == "fluid" ? fluid_sections : membrane_sections;
  toml::table part;
  for (const auto& [key, value] : root) {
    const std::string k(key.str());
    // The membrane reads fluid.density, fluid.ibm_kernel and domain.dx for its implicit update
    // (membrane/scene.hpp).
    const bool read_only = role != "fluid" && (k == "fluid" || k == "domain");
    if (own.count(k) || shared_sections.count(k) || read_only) part.insert(k, value);
  }
  std::ostringstream out;
  out << part;
  return out.str();
}



std::string local_endpoint(const std::filesystem::path& run_directory) {
  const std::string path = (std::filesystem::absolute(run_directory) / "coupler.sock").string();
  if (path.size() <= 107) return "ipc://" + path;
  const std::size_t hash = std::hash<std::string>{}(path);
  return "ipc:///tmp/plexus-" + std::to_string(hash) + ".sock";
}

std::vector<std::string> attached_files(const toml::table& root, const std::string& role) {
  std::vector<std::pair<std::string, std::string>> found;  // key path, file
  if (role == "fluid") {
    if (auto image = root["geometry"]["image"].value<std::string>()) found.emplace_back("geometry.image", *image);
  } else if (auto cells = root["cells"].as_array()) {
    for (std::size_t i = 0; i < cells->size(); ++i)
      if (const toml::table* cell = (*cells)[i].as_table())
        if (auto mesh = (*cell)["mesh"].value<std::string>())
          found.emplace_back("cells[" + std::to_string(i) + "].mesh", *mesh);
  }
  std::vector<std::string> files;
  for (const auto& [key, file] : found) {
    const std::filesystem::path p = std::filesystem::path(file).lexically_normal();
    if (p.is_absolute() || p.empty() || *p.begin() == "..")
      throw ConfigError(key, "'" + file + "' is not a path inside the scene's folder",
                        "put the file in or below the folder of the scene file and give its relative path");
    if (std::find(files.begin(), files.end(), p.string()) == files.end()) files.push_back(p.string());
  }
  return files;
}

std::vector<std::string> attached_files(const toml::table& root) {
  std::vector<std::string> files = attached_files(root, "fluid");
  for (auto& f : attached_files(root, "membrane"))
    if (std::find(files.begin(), files.end(), f) == files.end()) files.push_back(std::move(f));
  return files;
}

std::vector<std::string> reference_mesh_files(const toml::table& root, const std::filesystem::path& run_directory) {
  const toml::array* cells = root["cells"].as_array();
  std::vector<std::string> files, missing;
  for (std::size_t i = 0; cells && i < cells->size(); ++i) {
    const std::string name = "reference_meshes/cell_" + std::to_string(i) + ".ply";
    (std::filesystem::is_regular_file(run_directory / name) ? files : missing).push_back(name);
  }
  if (!files.empty() && !missing.empty())
    throw Error("the run directory " + run_directory.string() + " holds " + files.front() + " but not " +
                    missing.front() + " (one reference mesh per [[cells]] entry)",
                "start the run with plexus run, which writes every cell's reference mesh, or remove the folder "
                "reference_meshes to let plexus-membrane build the cells from the scene");
  return files;
}

}  // namespace plexus::coupler

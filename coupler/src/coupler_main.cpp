// plexus-coupler: owns the time loop, the protocol, checkpoints and the run directory.
//   plexus-coupler --scene SCENE.toml --out DIR --endpoint tcp://*:5555 [--restart] [--allow-plaintext]
//                  [--run-dir-mode 0700]
// Participants connect to the endpoint (plexus-fluid --connect ..., plexus-membrane --connect ...).
#include <CLI/CLI.hpp>

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include <deque>
#include <fstream>
#include <iostream>
#include <sstream>

#include "plexus/coupler/scene.hpp"
#include "plexus/coupler/step_loop.hpp"
#include "plexus/io/checksum.hpp"
#include "plexus/io/files.hpp"
#include "plexus/io/run_index.hpp"
#include "plexus/transport/curve.hpp"
#include "plexus/transport/zmq_endpoint.hpp"

namespace fs = std::filesystem;
using namespace plexus;

namespace {

std::vector<char> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

int main(int argc, char** argv) {
  transport::keep_message_buffers_mapped();
  CLI::App app{"plexus-coupler: the coupler of plexus"};
  std::string scene_path, out, endpoint;
  bool restart = false, allow_plaintext = false;
  app.add_option("--scene", scene_path, "scene file (TOML)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out, "run directory")->required();
  app.add_option("--endpoint", endpoint, "endpoint to bind (default: [coupling] endpoint of the scene)");
  app.add_flag("--restart", restart, "resume from the last checkpoint in the run directory");
  app.add_flag("--allow-plaintext", allow_plaintext,
               "bind a non-loopback tcp:// endpoint without CURVE (a private network only)");
  std::string dir_mode = "0700";
  app.add_option("--run-dir-mode", dir_mode,
                 "mode of the run directory when the coupler creates it (its log holds the session id)")
      ->capture_default_str();
  std::int64_t exchange_interval = 0;
  app.add_option("--exchange-interval", exchange_interval,
                 "fluid steps per exchange with the membranes (overrides [coupling] exchange_interval; plexus run "
                 "passes the one it chose for \"auto\")")
      ->check(CLI::Range(1, 1000));
  CLI11_PARSE(app, argc, argv);

  std::unique_ptr<coupler::StepLoop> loop;
  try {
    const ConfigDocument doc = load_config_file(scene_path);
    ConfigNode root(doc.root, "");
    const fs::path scene_dir = fs::path(scene_path).parent_path();
    const coupler::CouplerScene scene = coupler::read_coupler_scene(root, scene_dir);
    // The run directory is private unless asked otherwise: the session id in its logs lets a
    // local user forge messages (docs/protocol.md 8.1).
    if (!fs::exists(out)) {
      if (out.find('/') != std::string::npos && fs::path(out).has_parent_path())
        fs::create_directories(fs::path(out).parent_path());
      std::size_t used = 0;
      unsigned long parsed = 0;
      try {
        parsed = std::stoul(dir_mode, &used, 8);
      } catch (const std::exception&) {
      }
      if (used != dir_mode.size() || dir_mode.empty() || parsed > 0777)
        throw Error("--run-dir-mode '" + dir_mode + "' is not an octal mode", "give e.g. --run-dir-mode 0750");
      const mode_t mode = static_cast<mode_t>(parsed);
      if (mkdir(out.c_str(), mode) != 0 && errno != EEXIST)
        throw Error("cannot create the run directory " + out + ": " + std::strerror(errno),
                    "check that its parent exists and is writable");
      chmod(out.c_str(), mode);  // the mode as given, whatever the umask
    }
    io::prepare_output_directory(out);
    if (endpoint.empty()) endpoint = scene.endpoint.empty() ? coupler::local_endpoint(out) : scene.endpoint;

    coupler::LoopSettings settings;
    settings.duration = scene.duration;
    settings.steps = scene.steps;
    settings.output_interval = scene.output_interval;
    settings.output_every = scene.output_every;
    settings.output_times = scene.output_times;
    settings.checkpoint_interval = scene.checkpoint_interval;
    settings.checkpoint_every = scene.checkpoint_every;
    settings.run_directory = fs::absolute(out);
    settings.connect_timeout = std::chrono::milliseconds(static_cast<long>(scene.connect_timeout * 1000));
    settings.step_timeout = std::chrono::milliseconds(static_cast<long>(scene.step_timeout * 1000));
    settings.restart = restart;
    settings.max_frame_bytes = scene.max_frame_bytes;
    settings.scene_sha256 = io::scene_sha256(scene_path, coupler::attached_files(doc.root));
    settings.exchange_interval = exchange_interval > 0 ? exchange_interval : scene.exchange_interval;
    if (exchange_interval == 0 && scene.exchange_interval_auto)
      std::cout << "coupler: exchange_interval = \"auto\" is chosen by plexus run; started alone, the coupler "
                   "exchanges every step (give --exchange-interval N)\n";
    // Attachment bytes must outlive the handshake: they are sent borrowed (a deque keeps them in place).
    std::deque<std::vector<char>> attachment_bytes;
    auto plan = [&](const std::string& role, const std::string& part) {
      coupler::ParticipantPlan p{role, coupler::participant_config(doc.root, part), {}};
      for (const auto& file : coupler::attached_files(doc.root, part)) {
        const auto& b = attachment_bytes.emplace_back(read_bytes(scene_dir / file));
        if (b.empty())
          throw Error("cannot read '" + (scene_dir / file).string() + "' (or it is empty)",
                      "check the path given in the scene, relative to the scene file");
        p.attachments.push_back(protocol::Field::borrow_bytes(file, std::as_bytes(std::span<const char>(b.data(), b.size()))));
      }
      // The cells' reference meshes (docs/protocol.md 4.1.2), written by plexus run; the fluid gets
      // them too (1.3), so that it can tell the cells apart ([contact] wall_gap).
      if (part == "membrane" || (part == "fluid" && scene.has_cells)) {
        const auto meshes = coupler::reference_mesh_files(doc.root, settings.run_directory);
        for (const auto& name : meshes) {
          const auto& b = attachment_bytes.emplace_back(read_bytes(settings.run_directory / name));
          p.attachments.push_back(protocol::Field::borrow_bytes(name, std::as_bytes(std::span<const char>(b.data(), b.size()))));
        }
        if (meshes.empty() && part == "membrane")
          std::cout << "coupler: no reference meshes in " << (settings.run_directory / "reference_meshes").string()
                    << " (plexus run writes them): " << role << " builds its cells from the config\n";
      }
      settings.participants.push_back(std::move(p));
    };
    if (scene.has_fluid) plan("fluid", "fluid");
    if (scene.has_cells) plan("membrane/0", "membrane");

    std::vector<std::string> series;
    if (scene.has_fluid && !scene.fluid_fields.empty()) series.push_back("fluid.xdmf");
    if (scene.has_cells && scene.cell_output) series.push_back("cells.xdmf");
    if (!series.empty()) io::write_run_index(settings.run_directory, series);

    transport::RouterOptions options;
    options.liveness.heartbeat_interval = std::chrono::milliseconds(static_cast<long>(scene.heartbeat * 1000));
    options.liveness.heartbeat_timeout = 3 * options.liveness.heartbeat_interval;
    options.liveness.heartbeat_ttl = 3 * options.liveness.heartbeat_interval;
    options.allow_plaintext_network = allow_plaintext;
    options.limits.max_frame_bytes = scene.max_frame_bytes;
    if (scene.curve) {
      transport::CurveServer curve;
      curve.keys.secret_key = transport::read_key_file(scene.server_key.string());
      curve.keys.public_key = transport::read_key_file(scene.server_key.string() + ".pub");
      for (const auto& k : scene.allowed_keys) curve.allowed_clients.push_back(transport::read_key_file(k.string()));
      options.curve = curve;
    }
    zmq::context_t context;
    transport::ZmqRouter router(context, endpoint, options);
    settings.session = router.session();
    std::cout << "coupler: listening on " << router.endpoint() << " (session " << router.session() << ")\n"
              << std::flush;
    loop = std::make_unique<coupler::StepLoop>(router, settings);
    try {
      loop->handshake();
      const coupler::LoopSummary s = loop->run();
      std::ostringstream summary;
      summary << "steps " << s.first_step << " to " << s.last_step << ", dt " << s.dt << " s, t = " << s.time
              << " s, wall " << s.wall_seconds << " s, coupler waiting " << s.wait_seconds << " s, transferring "
              << s.transfer_seconds << " s\n";
      for (const auto& [role, c] : s.compute_seconds)
        summary << role << " computing " << c << " s, waiting " << s.wall_seconds - c << " s\n";
      io::write_file_atomically(settings.run_directory / "summary.txt", summary.str());
      std::cout << "coupler: " << summary.str() << std::flush;
      return 0;
    } catch (const coupler::RunFault& f) {
      std::cerr << "coupler: run aborted: " << f.message() << "\n";
      loop->abort_all(f.origin(), f.what());
      return 1;
    } catch (const std::exception& e) {
      // Anything else after the participants joined still ends the run for all of them.
      const std::string what = dynamic_cast<const Error*>(&e) ? static_cast<const Error&>(e).message() : e.what();
      std::cerr << "coupler: run aborted: coupler (an internal error): " << what << "\n";
      loop->abort_all("coupler", what);
      return 1;
    }
  } catch (const Error& e) {
    std::cerr << "coupler: error: " << e.message() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "coupler: error: " << e.what() << "\n";
    return 1;
  }
}

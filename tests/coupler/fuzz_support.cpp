#include "fuzz_support.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <hdf5.h>
#include "plexus/transport/endpoint.hpp"
#include <toml++/toml.h>

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace plexus::fuzz {

bool send_frames(zmq::socket_t& socket, const Frames& frames, const std::string* to) {
  if (frames.empty()) return true;
  try {
    if (to && !socket.send(zmq::buffer(*to), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) return false;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto flags = i + 1 < frames.size() ? zmq::send_flags::sndmore | zmq::send_flags::dontwait
                                               : zmq::send_flags::dontwait;
      if (!socket.send(zmq::const_buffer(frames[i].data(), frames[i].size()), flags)) return false;
    }
  } catch (const zmq::error_t&) {
    return false;  // e.g. a ROUTER's peer that is gone
  }
  return true;
}

std::optional<Got> receive(zmq::socket_t& socket, bool router, std::chrono::milliseconds timeout) {
  zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, timeout) <= 0) return std::nullopt;
  std::vector<zmq::message_t> parts;
  for (;;) {
    zmq::message_t part;
    if (!socket.recv(part, zmq::recv_flags::dontwait)) break;
    const bool more = part.more();
    parts.push_back(std::move(part));
    if (!more) break;
  }
  Got got;
  std::size_t first = 0;
  if (router && !parts.empty()) {
    got.from = parts[0].to_string();
    first = 1;
  }
  std::vector<std::span<const std::byte>> spans;
  for (std::size_t i = first; i < parts.size(); ++i)
    spans.emplace_back(static_cast<const std::byte*>(parts[i].data()), parts[i].size());
  try {
    got.message = protocol::decode(spans);
  } catch (const std::exception& e) {
    got.refusal = e.what();
  }
  return got;
}

std::optional<std::uint64_t> session_in_log(const fs::path& log) {
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    const auto at = line.find("(session ");
    if (line.find("listening on") != std::string::npos && at != std::string::npos)
      return std::strtoull(line.c_str() + at + 9, nullptr, 10);
  }
  return std::nullopt;
}

bool wait_for_text(const fs::path& log, const std::string& text, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {  // at least once, also for a timeout of 0
    std::ifstream in(log);
    std::stringstream s;
    s << in.rdbuf();
    if (s.str().find(text) != std::string::npos) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(20ms);
  }
}

std::string Injected::summary() const {
  std::ostringstream s;
  s << cases << " fuzzed messages over " << strangers << " connections (";
  bool first = true;
  for (const auto& [family, n] : by_family) {
    s << (first ? "" : ", ") << family << " " << n;
    first = false;
  }
  s << "), " << floods << " HELLO floods, " << cuts << " messages cut mid-transfer, " << raw << " raw sockets";
  return s.str();
}

namespace {

// A stranger's DEALER: closed right after its messages, which ZeroMQ still delivers (linger).
zmq::socket_t stranger_socket(zmq::context_t& ctx, const std::string& endpoint, const std::string& id, int linger_ms) {
  zmq::socket_t s(ctx, zmq::socket_type::dealer);
  if (!id.empty()) s.set(zmq::sockopt::routing_id, id);  // else the ROUTER gives it a binary id
  s.set(zmq::sockopt::linger, linger_ms);
  s.set(zmq::sockopt::sndhwm, 100000);
  s.set(zmq::sockopt::reconnect_ivl, -1);  // once dropped, it stays away
  s.connect(endpoint);
  return s;
}

bool hello_as_fluid(const Frames& frames) {
  try {
    std::vector<std::span<const std::byte>> spans(frames.begin(), frames.end());
    const protocol::Message m = protocol::decode(spans);
    return m.type() == protocol::MessageType::hello && protocol::read_hello(m).role == "fluid";
  } catch (const std::exception&) {
    return false;
  }
}

// Bytes on a plain socket to the endpoint (no ZMTP greeting, or half of one), then a close.
void raw_bytes(const std::string& address, Generator& gen) {
  int fd = -1;
  if (address.find(':') != std::string::npos && address.front() != '/') {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(std::stoi(address.substr(address.rfind(':') + 1))));
    inet_pton(AF_INET, address.substr(0, address.rfind(':')).c_str(), &a.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      return;
    }
  } else {
    fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, address.c_str(), sizeof a.sun_path - 1);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      return;
    }
  }
  std::vector<unsigned char> bytes;
  if (gen.below(2)) {  // the start of a ZMTP 3 greeting: signature, version, then garbage
    bytes = {0xff, 0, 0, 0, 0, 0, 0, 0, 1, 0x7f, 3, 0};
    for (std::uint64_t i = 0, n = gen.below(60); i < n; ++i) bytes.push_back(static_cast<unsigned char>(gen.below(256)));
  } else {
    for (std::uint64_t i = 0, n = 1 + gen.below(300); i < n; ++i) bytes.push_back(static_cast<unsigned char>(gen.below(256)));
  }
  (void)!::write(fd, bytes.data(), bytes.size());
  ::close(fd);
}

}  // namespace

Injected inject_strangers(const std::string& endpoint, const std::string& raw_address, std::uint64_t session,
                          Generator& gen, std::size_t cases, const std::function<bool()>& stop) {
  Injected done;
  zmq::context_t ctx;
  std::optional<zmq::socket_t> current;
  std::string id;
  std::uint64_t sequence = 0, left = 0;
  const std::vector<protocol::Message> known = golden_bases(session);
  for (std::size_t i = 0; i < cases && !(stop && stop()); ++i) {
    if (!current || left == 0) {
      current.reset();  // a disconnect after its messages
      id = gen.below(8) == 0 ? std::string() : gen.routing_id();
      current.emplace(stranger_socket(ctx, endpoint, id, 1000));
      sequence = 0;
      left = 1 + gen.below(8);
      ++done.strangers;
    }
    std::vector<protocol::Message> bases = gen.below(2) ? known : golden_bases(gen.rng()());
    for (auto& b : bases) b.header.sequence = sequence;
    Case c = gen.next(bases);
    if (id == "fluid" && hello_as_fluid(c.frames)) continue;
    send_frames(*current, c.frames);
    ++sequence;
    --left;
    ++done.cases;
    ++done.by_family[std::string(name(c.family))];
    if (i % 40 != 39) continue;
    switch ((i / 40) % 3) {
      case 0: {  // a HELLO flood: 30 connections, some with the same routing id
        std::vector<zmq::socket_t> flood;
        for (int k = 0; k < 30; ++k) {
          const std::string role = k % 3 == 0 ? "membrane/0" : "flood-" + std::to_string(gen.below(20));
          flood.push_back(stranger_socket(ctx, endpoint, role, 500));
          protocol::Message hello = protocol::make_hello({k % 5 == 0 ? "fluid" : role, "flood", {}});
          send_frames(flood.back(), stamped(hello, 0, 0));
        }
        ++done.floods;
        break;
      }
      case 1: {  // a valid POSITIONS_FORCES of 20 000 nodes (960 kB), cut by closing mid-transfer
        zmq::socket_t cut = stranger_socket(ctx, endpoint, "cutter-" + std::to_string(i), 0);
        std::this_thread::sleep_for(30ms);  // connected
        std::vector<double> nodes(3 * 20000, 1e-6);
        send_frames(cut, stamped(protocol::make_positions_forces(1, 1e-7, 1e-7, nodes, nodes), session, 0));
        cut.close();
        ++done.cuts;
        break;
      }
      default:
        if (!raw_address.empty()) raw_bytes(raw_address, gen);
        ++done.raw;
    }
  }
  return done;
}

bool answers_a_stranger(const std::string& endpoint, std::chrono::milliseconds timeout) {
  zmq::context_t ctx;
  const Frames garbage = {{std::byte{'G'}, std::byte{'E'}, std::byte{'T'}}};
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  // Every probe stays open: an ERROR that comes late, once the coupler has read the strangers
  // queued before it, still counts.
  std::vector<zmq::socket_t> probes;
  for (int k = 0; std::chrono::steady_clock::now() < deadline; ++k) {
    probes.push_back(stranger_socket(ctx, endpoint, "probe-" + std::to_string(k), 0));
    send_frames(probes.back(), garbage);
    const auto next = std::chrono::steady_clock::now() + 400ms;
    while (std::chrono::steady_clock::now() < next) {
      std::vector<zmq::pollitem_t> items;
      for (auto& probe : probes) items.push_back({probe.handle(), 0, ZMQ_POLLIN, 0});
      if (zmq::poll(items, 50ms) <= 0) continue;
      for (std::size_t i = 0; i < probes.size(); ++i) {
        if (!(items[i].revents & ZMQ_POLLIN)) continue;
        const auto answer = receive(probes[i], false, 0ms);
        if (answer && answer->message && answer->message->type() == protocol::MessageType::error) return true;
      }
    }
  }
  return false;
}

fs::path small_coupled_scene(const fs::path& dir, int steps, int output_every, int checkpoint_every,
                             const std::string& endpoint) {
  toml::table scene =
      toml::parse_file((fs::path(PLEXUS_SOURCE_DIR) / "tests" / "coupler" / "scenes" / "conform_membrane.toml").string());
  scene.insert_or_assign("time", toml::table{{"steps", steps}});
  // Walls moving at 20 mm/s: a shear flow that deforms the cell, so that the results are not zeros.
  scene["boundaries"].as_table()->insert_or_assign("z", "moving-walls");
  scene["boundaries"].as_table()->insert_or_assign("wall_velocity", "20 mm/s");
  scene.insert_or_assign("output", toml::table{{"every", output_every}, {"fluid", toml::array{"velocity"}}, {"cells", true}});
  if (checkpoint_every > 0) scene.insert_or_assign("checkpoint", toml::table{{"every", checkpoint_every}});
  if (!endpoint.empty()) scene.insert_or_assign("coupling", toml::table{{"endpoint", endpoint}});
  fs::create_directories(dir);
  const fs::path path = dir / "fuzz_coupled.toml";
  std::ofstream(path) << scene << "\n";
  return path;
}

namespace {

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every dataset and attribute of an HDF5 file: its path ("cells/positions", "./@step"), then its
// raw bytes (datasets in the native type, attributes in their own: fixed-length strings, numbers).
using Contents = std::map<std::string, std::string>;
struct Visit {
  Contents* found;
  std::string object;
};

herr_t read_attribute(hid_t object, const char* name, const H5A_info_t*, void* data) {
  auto& v = *static_cast<Visit*>(data);
  const hid_t a = H5Aopen(object, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(a);
  const hid_t space = H5Aget_space(a);
  std::string bytes(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)) * H5Tget_size(type), '\0');
  if (H5Aread(a, type, bytes.data()) < 0) bytes = "(unreadable)";
  (*v.found)[v.object + "@" + name] = std::move(bytes);
  H5Sclose(space);
  H5Tclose(type);
  H5Aclose(a);
  return 0;
}

herr_t read_object(hid_t root, const char* name, const H5O_info_t* info, void* data) {
  auto& found = *static_cast<Contents*>(data);
  const hid_t object = H5Oopen(root, name, H5P_DEFAULT);
  Visit v{&found, name};
  H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, read_attribute, &v);
  if (info->type == H5O_TYPE_DATASET) {
    const hid_t type = H5Dget_type(object);
    const hid_t native = H5Tget_native_type(type, H5T_DIR_DEFAULT);
    const hid_t space = H5Dget_space(object);
    std::string bytes(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)) * H5Tget_size(native), '\0');
    if (!bytes.empty() && H5Dread(object, native, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()) < 0) bytes = "(unreadable)";
    found[name] = std::move(bytes);
    H5Sclose(space);
    H5Tclose(native);
    H5Tclose(type);
  }
  H5Oclose(object);
  return 0;
}

Contents contents(const fs::path& file) {
  Contents out;
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return {{"(unreadable)", file.string()}};
  H5Ovisit2(f, H5_INDEX_NAME, H5_ITER_NATIVE, read_object, &out, H5O_INFO_BASIC);  // HDF5 1.10
  H5Fclose(f);
  return out;
}

bool left_out(const fs::path& relative, bool same_scene) {
  const std::string name = relative.filename().string();
  const std::string ext = relative.extension().string();
  return ext == ".log" || ext == ".sock" || name == "summary.txt" || name == "scene.toml";
}

// A checkpoint manifest without what two identical runs may differ in: the SHA-256 of its HDF5
// files (HDF5 stores each dataset's creation time; their contents are compared one by one) and,
// when the scenes differ (another endpoint), the scene's.
std::string comparable_manifest(const std::string& text, bool same_scene) {
  std::istringstream in(text);
  std::string out;
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("file ") && line.find(".h5 ") != std::string::npos) line = line.substr(0, line.rfind(' '));
    if (!same_scene && line.starts_with("scene_sha256 ")) continue;
    out += line + "\n";
  }
  return out;
}

}  // namespace

std::vector<std::string> compare_runs(const fs::path& a, const fs::path& b, bool same_scene, std::size_t* compared) {
  std::vector<std::string> diffs;
  std::set<fs::path> files_a, files_b;
  for (const auto& [root, files] : {std::pair{a, &files_a}, std::pair{b, &files_b}})
    for (const auto& e : fs::recursive_directory_iterator(root))
      if (e.is_regular_file() && !left_out(fs::relative(e.path(), root), same_scene))
        files->insert(fs::relative(e.path(), root));
  for (const auto& f : files_a)
    if (!files_b.count(f)) diffs.push_back(f.string() + " only in the undisturbed run");
  for (const auto& f : files_b)
    if (!files_a.count(f)) diffs.push_back(f.string() + " only in the disturbed run");
  std::size_t n = 0;
  for (const auto& f : files_a) {
    if (!files_b.count(f)) continue;
    ++n;
    if (f.extension() == ".h5") {
      const auto da = contents(a / f), db = contents(b / f);
      if (da.empty()) diffs.push_back(f.string() + ": neither datasets nor attributes");
      if (da != db) {
        std::string which;
        for (const auto& [name, bytes] : da)
          if (!db.count(name) || db.at(name) != bytes) which += " " + name;
        diffs.push_back(f.string() + ": datasets or attributes differ:" + (which.empty() ? " (another set)" : which));
      }
    } else if (f.filename() == "manifest.txt") {
      if (comparable_manifest(file_bytes(a / f), same_scene) != comparable_manifest(file_bytes(b / f), same_scene))
        diffs.push_back(f.string() + ": steps, times or files differ");
    } else if (file_bytes(a / f) != file_bytes(b / f)) {
      diffs.push_back(f.string() + ": bytes differ");
    }
  }
  if (compared) *compared = n;
  return diffs;
}

std::string log_faults(const fs::path& log) {
  const std::string text = file_bytes(log);
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if ((c < 0x20 && c != '\n' && c != '\t') || c == 0x7f) {
      const std::size_t from = text.rfind('\n', i) == std::string::npos ? 0 : text.rfind('\n', i) + 1;
      return "control character " + std::to_string(c) + " at byte " + std::to_string(i) + " of " + log.string() +
             ", in the line: " + transport::printable_id(text.substr(from, std::min<std::size_t>(200, i - from + 40)), 200);
    }
  }
  // Every line is the coupler's own: "coupler: ...", or the summary's "<role> computing ..." lines. A
  // newline a stranger slipped into a quoted text would start a line of another form.
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty() && !line.starts_with("coupler: ") && !line.starts_with("fluid computing ") &&
        !(line.starts_with("membrane/") && line.find(" computing ") != std::string::npos))
      return "a line that is not the coupler's in " + log.string() + ": " + transport::printable_id(line, 200);
  const auto aborted = text.find("run aborted");
  if (aborted != std::string::npos) return "a 'run aborted' line in " + log.string() + ": " + text.substr(aborted, 200);
  return "";
}

}  // namespace plexus::fuzz

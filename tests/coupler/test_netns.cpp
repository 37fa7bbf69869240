// The coupled capsule scene with the three processes on separate network nodes: three Linux
// network namespaces joined by a bridge in the coupler's namespace (private 10.231.0.0/24),
// plexus-coupler bound to its bridge address over plain TCP, plexus-fluid and plexus-membrane
// connecting from the two others. The result must equal the one-machine `plexus run` bit for bit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;
using namespace std::chrono_literals;

namespace {

const fs::path ip_tool = "/usr/sbin/ip";

int ip(const std::string& args, const fs::path& log) {
  return std::system((ip_tool.string() + " " + args + " >>" + log.string() + " 2>&1").c_str());
}

// The three namespaces and their links; removed when it goes out of scope, even on failure
// (deleting a namespace deletes the interfaces in it).
class Nodes {
 public:
  explicit Nodes(const fs::path& log) : log_(log) {
    const std::string tag = std::to_string(getpid());
    for (const char* role : {"coupler", "fluid", "membrane"}) names_.push_back("plexus-" + std::string(role) + "-" + tag);
  }
  ~Nodes() {
    for (const auto& n : created_) ip("netns delete " + n, log_);
  }

  // Creates the namespaces; false (with the failing command in `error`) when not permitted.
  bool create(std::string& error) {
    for (const auto& n : names_) {
      if (ip("netns add " + n, log_) != 0) return fail("ip netns add " + n, error);
      created_.push_back(n);
    }
    const std::string& c = coupler();
    const std::vector<std::string> commands{
        "-n " + c + " link add br0 type bridge",
        "-n " + c + " link add to-fluid type veth peer name eth0 netns " + fluid(),
        "-n " + c + " link add to-membrane type veth peer name eth0 netns " + membrane(),
        "-n " + c + " link set to-fluid master br0",
        "-n " + c + " link set to-membrane master br0",
        "-n " + c + " addr add 10.231.0.1/24 dev br0",
        "-n " + fluid() + " addr add 10.231.0.2/24 dev eth0",
        "-n " + membrane() + " addr add 10.231.0.3/24 dev eth0",
        "-n " + c + " link set br0 up",
        "-n " + c + " link set to-fluid up",
        "-n " + c + " link set to-membrane up",
        "-n " + fluid() + " link set eth0 up",
        "-n " + membrane() + " link set eth0 up",
    };
    for (const auto& cmd : commands)
      if (ip(cmd, log_) != 0) return fail("ip " + cmd, error);
    for (const auto& n : names_)
      if (ip("-n " + n + " link set lo up", log_) != 0) return fail("ip -n " + n + " link set lo up", error);
    return true;
  }

  const std::string& coupler() const { return names_[0]; }
  const std::string& fluid() const { return names_[1]; }
  const std::string& membrane() const { return names_[2]; }

 private:
  bool fail(const std::string& command, std::string& error) {
    error = "'" + command + "' failed (see " + log_.string() + ")";
    return false;
  }
  fs::path log_;
  std::vector<std::string> names_, created_;
};

std::string snapshot(const char* kind, std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "%s_%08lld.h5", kind, static_cast<long long>(step));
  return name;
}

TEST(SeparateNodes, CapsuleShearOverTcpEqualsTheOneMachineRun) {
  if (geteuid() != 0) GTEST_SKIP() << "creating network namespaces needs root (ip netns add)";
  if (!fs::exists(ip_tool)) GTEST_SKIP() << ip_tool << " (iproute2) is missing";
  const fs::path dir = fresh_directory("netns");
  Nodes nodes(dir / "ip.log");
  std::string error;
  if (!nodes.create(error)) GTEST_SKIP() << "network namespaces not permitted here: " << error;

  constexpr std::int64_t steps = 100, every = 50;
  const std::string endpoint = "tcp://10.231.0.1:5571";
  const fs::path local_scene = capsule_scene(dir / "local", steps, every, 0);
  const fs::path local = dir / "local" / "run";
  ASSERT_EQ(run({program("plexus").string(), "run", local_scene.string(), "--out", local.string()}, dir / "local.log"),
            0)
      << read_text(dir / "local.log");

  const fs::path scene = capsule_scene(dir / "nodes", steps, every, 0, endpoint);
  const fs::path out = dir / "nodes" / "run";
  const std::string in = ip_tool.string();
  Child coupler({in, "netns", "exec", nodes.coupler(), program("plexus-coupler").string(), "--scene", scene.string(),
                 "--out", out.string(), "--allow-plaintext"},
                dir / "coupler.log");
  Child fluid({in, "netns", "exec", nodes.fluid(), program("plexus-fluid").string(), "--connect", endpoint},
              dir / "fluid.log");
  Child membrane({in, "netns", "exec", nodes.membrane(), program("plexus-membrane").string(), "--connect", endpoint},
                 dir / "membrane.log");
  EXPECT_EQ(coupler.wait(60s), 0) << read_text(dir / "coupler.log");
  EXPECT_EQ(fluid.wait(10s), 0) << read_text(dir / "fluid.log");
  EXPECT_EQ(membrane.wait(10s), 0) << read_text(dir / "membrane.log");
  // The participants really joined over the bridge, not through a shared socket file.
  EXPECT_NE(read_text(dir / "coupler.log").find("listening on " + endpoint), std::string::npos)
      << read_text(dir / "coupler.log");

  for (const auto& [kind, dataset] : {std::pair{"cells", "/cell_0/positions"}, std::pair{"fluid", "/velocity"}}) {
    const auto a = read_dataset(local / snapshot(kind, steps), dataset);
    const auto b = read_dataset(out / snapshot(kind, steps), dataset);
    ASSERT_EQ(a.size(), b.size()) << kind;
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << kind << dataset << "[" << i << "]";
  }
  EXPECT_EQ(read_text(local / "cell_0.csv"), read_text(out / "cell_0.csv"));
}

}  // namespace

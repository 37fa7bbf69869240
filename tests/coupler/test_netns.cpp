// The coupled capsule scene with the three processes on separate network nodes: three Linux
// network namespaces joined by a bridge in the coupler's namespace (private 10.231.0.0/24),
// plexus-coupler bound to its bridge address over plain TCP, plexus-fluid and plexus-membrane
// connecting from the two others. The result must equal the one-machine `plexus run` bit for bit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <stdexcept>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;
using namespace std::chrono_literals;

namespace {

const fs::path ip_tool = "/usr/sbin/ip";

int ip(const std::string& args, const fs::path& log) {
  return std::system((ip_tool.string() + " " + args + " >>" + log.string() + " 2>&1").c_str());
}

// The namespaces ("nodes") and their links: the coupler's node first, holding a bridge, and one
// veth from it to each other node; node i has 10.231.0.(i+1). Removed when it goes out of scope,
// even on failure (deleting a namespace deletes the interfaces in it).
class Nodes {
 public:
  Nodes(const fs::path& log, std::vector<std::string> roles = {"coupler", "fluid", "membrane"})
      : log_(log), roles_(std::move(roles)) {
    const std::string tag = std::to_string(getpid());
    for (const auto& role : roles_) names_.push_back("plexus-" + role + "-" + tag);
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
    const std::string& c = names_[0];
    std::vector<std::string> commands{"-n " + c + " link add br0 type bridge"};
    for (std::size_t i = 1; i < names_.size(); ++i) {
      const std::string veth = "to-" + roles_[i];
      commands.push_back("-n " + c + " link add " + veth + " type veth peer name eth0 netns " + names_[i]);
      commands.push_back("-n " + c + " link set " + veth + " master br0");
    }
    commands.push_back("-n " + c + " addr add " + address(0) + "/24 dev br0");
    for (std::size_t i = 1; i < names_.size(); ++i)
      commands.push_back("-n " + names_[i] + " addr add " + address(i) + "/24 dev eth0");
    commands.push_back("-n " + c + " link set br0 up");
    for (std::size_t i = 1; i < names_.size(); ++i) {
      commands.push_back("-n " + c + " link set to-" + roles_[i] + " up");
      commands.push_back("-n " + names_[i] + " link set eth0 up");
    }
    for (const auto& cmd : commands)
      if (ip(cmd, log_) != 0) return fail("ip " + cmd, error);
    for (const auto& n : names_)
      if (ip("-n " + n + " link set lo up", log_) != 0) return fail("ip -n " + n + " link set lo up", error);
    return true;
  }

  // The namespace of a role.
  const std::string& operator[](const std::string& role) const { return names_[index(role)]; }
  std::string address(const std::string& role) const { return address(index(role)); }
  const std::string& coupler() const { return (*this)["coupler"]; }
  const std::string& fluid() const { return (*this)["fluid"]; }
  const std::string& membrane() const { return (*this)["membrane"]; }

 private:
  static std::string address(std::size_t i) { return "10.231.0." + std::to_string(i + 1); }
  std::size_t index(const std::string& role) const {
    const auto it = std::find(roles_.begin(), roles_.end(), role);
    if (it == roles_.end()) throw std::logic_error("no node " + role);
    return static_cast<std::size_t>(it - roles_.begin());
  }
  bool fail(const std::string& command, std::string& error) {
    error = "'" + command + "' failed (see " + log_.string() + ")";
    return false;
  }
  fs::path log_;
  std::vector<std::string> roles_, names_, created_;
};

std::string snapshot(const char* kind, std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "%s_%08lld.h5", kind, static_cast<long long>(step));
  return name;
}

// The last snapshot's cell positions and fluid velocity, and the cell's CSV series, bit for bit.
void expect_same_run(const fs::path& local, const fs::path& out, std::int64_t steps) {
  for (const auto& [kind, dataset] : {std::pair{"cells", "/cell_0/positions"}, std::pair{"fluid", "/velocity"}}) {
    const auto a = read_dataset(local / snapshot(kind, steps), dataset);
    const auto b = read_dataset(out / snapshot(kind, steps), dataset);
    ASSERT_EQ(a.size(), b.size()) << kind;
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << kind << dataset << "[" << i << "]";
  }
  EXPECT_EQ(read_text(local / "cell_0.csv"), read_text(out / "cell_0.csv"));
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

  expect_same_run(local, out, steps);
}

#ifdef PLEXUS_MPIEXEC
// The bytes a node's eth0 received and sent.
std::uint64_t link_bytes(const std::string& node, const fs::path& file) {
  const std::string stats = "/sys/class/net/eth0/statistics/";
  // ip netns exec mounts the namespace's own /sys, where eth0 is that node's end of the veth.
  if (std::system((ip_tool.string() + " netns exec " + node + " cat " + stats + "rx_bytes " + stats + "tx_bytes >" +
                   file.string() + " 2>&1")
                      .c_str()) != 0)
    throw std::runtime_error("cannot read the counters of " + node + ": " + read_text(file));
  std::ifstream in(file);
  std::uint64_t rx = 0, tx = 0;
  in >> rx >> tx;
  return rx + tx;
}

// The same capsule with the fluid as 2 MPI ranks, each on a node of its own: mpirun on the
// coupler's node (as on a cluster's head node) starts one orted per host of a hostfile through
// its rsh launcher, whose agent (plm_rsh_agent, in place of ssh) runs the command in the network
// namespace named after the host. The ranks' MPI traffic (btl tcp,self) and mpirun's own (oob)
// go over the bridge only (btl_tcp_if_include, oob_tcp_if_include); rank 0 talks to the coupler.
// The result must equal the one-machine, one-rank `plexus run` bit for bit.
// Mutations run and seen failing: mpirun -np 1 (the second rank not taking part; the fields are
// still bit-identical, the log's "fluid: 2 ranks" fails), and the agent starting the second host's
// orted in the first fluid node's namespace (the ranks then meet over that node's loopback: the
// second fluid node's link carries no halo).
TEST(SeparateNodes, CapsuleShearWithTwoFluidRanksOnTwoNodesEqualsTheOneRankRun) {
  if (geteuid() != 0) GTEST_SKIP() << "creating network namespaces needs root (ip netns add)";
  if (!fs::exists(ip_tool)) GTEST_SKIP() << ip_tool << " (iproute2) is missing";
  const fs::path dir = fresh_directory("netns-ranks");
  Nodes nodes(dir / "ip.log", {"coupler", "fluid", "membrane", "fluid1"});
  std::string error;
  if (!nodes.create(error)) GTEST_SKIP() << "network namespaces not permitted here: " << error;

  constexpr std::int64_t steps = 100, every = 50;
  const std::string endpoint = "tcp://" + nodes.address("coupler") + ":5572";
  const fs::path local_scene = capsule_scene(dir / "local", steps, every, 0);
  const fs::path local = dir / "local" / "run";
  ASSERT_EQ(run({program("plexus").string(), "run", local_scene.string(), "--out", local.string()}, dir / "local.log"),
            0)
      << read_text(dir / "local.log");

  // The hostfile names the two fluid nodes, one slot each: rank 0 on "fluid", rank 1 on "fluid1".
  const fs::path hosts = dir / "hosts";
  std::ofstream(hosts) << nodes.fluid() << " slots=1\n" << nodes["fluid1"] << " slots=1\n";
  // mpirun calls the agent as `agent HOST COMMAND...`, COMMAND one shell line (as ssh would get it).
  const fs::path agent = dir / "netns-agent.sh";
  std::ofstream(agent) << "#!/bin/sh\n"
                       << "host=$1; shift\n"
                       << "case \"$host\" in " << nodes.fluid() << "|" << nodes["fluid1"] << ") ;;\n"
                       << "  *) echo \"netns agent: unknown host $host\" >&2; exit 1 ;;\nesac\n"
                       << "echo \"$host\" >>" << (dir / "agent.log").string() << "\n"
                       << "exec " << ip_tool.string() << " netns exec \"$host\" /bin/sh -c \"$*\"\n";
  fs::permissions(agent, fs::perms::owner_all);
  const std::string subnet = "10.231.0.0/24";

  const fs::path scene = capsule_scene(dir / "nodes", steps, every, 0, endpoint);
  const fs::path out = dir / "nodes" / "run";
  const std::string in = ip_tool.string();
  Child coupler({in, "netns", "exec", nodes.coupler(), program("plexus-coupler").string(), "--scene", scene.string(),
                 "--out", out.string(), "--allow-plaintext"},
                dir / "coupler.log");
  Child fluid({in, "netns", "exec", nodes.coupler(), PLEXUS_MPIEXEC, "--allow-run-as-root", "-np", "2",
               "--hostfile", hosts.string(), "--bind-to", "none",
               "--mca", "plm_rsh_agent", agent.string(),
               "--mca", "btl", "tcp,self", "--mca", "btl_tcp_if_include", subnet,
               "--mca", "oob_tcp_if_include", subnet,
               // No topology in shared memory between orted and its ranks: Open MPI 4.1's search
               // for a free address range for it once crashed an orted here (segfault in
               // hwloc_shmem_topology_write at daemon start-up, the fluid never joined).
               "--mca", "rtc_hwloc_vmhole", "none",
               "-x", "OMP_NUM_THREADS=1", "-x", "OMP_WAIT_POLICY=PASSIVE",
               // --overlap: the sweep overlapped with the exchange, as across a network it is meant to be.
               program("plexus-fluid").string(), "--connect", endpoint, "--overlap"},
              dir / "fluid.log");
  Child membrane({in, "netns", "exec", nodes.membrane(), program("plexus-membrane").string(), "--connect", endpoint},
                 dir / "membrane.log");
  EXPECT_EQ(coupler.wait(60s), 0) << read_text(dir / "coupler.log");
  EXPECT_EQ(fluid.wait(10s), 0) << read_text(dir / "fluid.log");
  EXPECT_EQ(membrane.wait(10s), 0) << read_text(dir / "membrane.log");
  EXPECT_NE(read_text(dir / "coupler.log").find("listening on " + endpoint), std::string::npos)
      << read_text(dir / "coupler.log");

  // Both ranks took part, each started on its own node ...
  const std::string fluid_log = read_text(dir / "fluid.log");
  std::smatch halo;
  ASSERT_TRUE(std::regex_search(fluid_log, halo, std::regex("fluid: 2 ranks, .* halo ([0-9]+) populations")))
      << fluid_log;
  std::vector<std::string> started;
  std::ifstream agent_log(dir / "agent.log");
  for (std::string line; std::getline(agent_log, line);) started.push_back(line);
  std::sort(started.begin(), started.end());
  EXPECT_EQ(started, (std::vector<std::string>{nodes.fluid(), nodes["fluid1"]}));
  // ... and every step's halo crossed the second fluid node's link: with two ranks, each
  // population of it is sent or received by rank 1.
  const std::uint64_t halo_bytes = std::stoull(halo[1]) * 8;
  EXPECT_GE(link_bytes(nodes["fluid1"], dir / "fluid1-link.txt"), halo_bytes * steps)
      << "halo " << halo_bytes << " B per step";

  expect_same_run(local, out, steps);
}
#endif

}  // namespace

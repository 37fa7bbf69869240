// Every malformed scene of tests/configs/bad is refused by `plexus check` with a non-zero exit
// and a message naming the key (or the cause) given on the file's first line, "# expect: KEY";
// every shipped scene in configs/ passes.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;

namespace {

struct Result {
  int status;
  std::string output;
};

Result check(const fs::path& scene) {
  const std::string cmd = std::string(PLEXUS_BINARY_DIR) + "/bin/plexus check '" + scene.string() + "' 2>&1";
  Result r{0, {}};
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  r.status = pclose(p);
  return r;
}

std::string expected_of(const fs::path& scene) {
  std::ifstream in(scene);
  std::string line;
  std::getline(in, line);
  const std::string tag = "# expect: ";
  return line.rfind(tag, 0) == 0 ? line.substr(tag.size()) : "";
}

}  // namespace

TEST(SceneCorpus, EveryMalformedSceneIsRefusedNamingTheKey) {
  int files = 0;
  for (const auto& e : fs::directory_iterator(fs::path(PLEXUS_SOURCE_DIR) / "tests/configs/bad")) {
    const std::string expect = expected_of(e.path());
    ASSERT_FALSE(expect.empty()) << e.path() << " has no '# expect:' line";
    const Result r = check(e.path());
    ++files;
    if (expect == "ok") {
      EXPECT_EQ(r.status, 0) << e.path() << "\n" << r.output;
      continue;
    }
    EXPECT_NE(r.status, 0) << e.path() << " was accepted:\n" << r.output;
    EXPECT_NE(r.output.find(expect), std::string::npos) << e.path() << ": expected '" << expect << "' in\n" << r.output;
    EXPECT_NE(r.output.find("fix:"), std::string::npos) << e.path() << ": no fix given in\n" << r.output;
  }
  EXPECT_GE(files, 15);
}

TEST(SceneCorpus, ShippedScenesPassTheCheck) {
  for (const auto& e : fs::directory_iterator(fs::path(PLEXUS_SOURCE_DIR) / "configs")) {
    if (e.path().extension() != ".toml") continue;
    const Result r = check(e.path());
    EXPECT_EQ(r.status, 0) << e.path() << "\n" << r.output;
    EXPECT_NE(r.output.find("check: ok"), std::string::npos) << r.output;
  }
}

// plexus-golden <directory>: writes <type>.bin for the example message of every type.
#include <fstream>
#include <iostream>

#include "golden_examples.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: plexus-golden <directory>\n  writes the golden byte file of every message type\n";
    return 2;
  }
  for (const auto& example : plexus::protocol::golden::examples()) {
    const auto bytes = plexus::protocol::golden::container(plexus::protocol::encode(example.message));
    const std::string path = std::string(argv[1]) + "/" + example.file + ".bin";
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!out) {
      std::cerr << "plexus-golden: cannot write " << path << "\n  fix: create the directory or check its permissions\n";
      return 1;
    }
    std::cout << path << " (" << bytes.size() << " bytes)\n";
  }
  return 0;
}

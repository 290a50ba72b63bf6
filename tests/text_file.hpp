// A file's whole text, for the tests of engine/, scripting/ and the runs under mpirun (which
// link neither the engine nor the interpreter): standard library only.
#pragma once
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace lpm::test {

// "" for a file that cannot be opened.
inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace lpm::test

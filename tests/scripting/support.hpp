// Helpers of the scripting tests: scripts run in-process through an Interpreter, and the
// lpm executable run as a child with files for its stdin, stdout and stderr.
#pragma once
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../text_file.hpp"
#include "scripting/interpreter.hpp"

namespace lpm::test {

namespace fs = std::filesystem;

// A fresh directory per test case, removed at the end.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() /
            ("lpm_scripting_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

inline std::string read_file(const std::string& path) { return read_text(path); }

inline std::string data_file(const std::string& name) {
  return std::string(LPM_SOURCE_DIR) + "/tests/scripting/data/" + name;
}

// Runs code (chunk "=test") and returns the error message, "" on success.
inline std::string run_error(scripting::Interpreter& lua, const std::string& code,
                             const std::string& chunk = "=test") {
  std::string error;
  if (lua.run_string(code, chunk, &error)) return "";
  return error;
}

// Runs code that must succeed.
inline void run_ok(scripting::Interpreter& lua, const std::string& code) {
  const std::string error = run_error(lua, code);
  INFO(code);
  REQUIRE_MESSAGE(error.empty(), error);
}

// The number an expression evaluates to.
inline double eval(scripting::Interpreter& lua, const std::string& expression) {
  lua_State* L = lua.state();
  const std::string code = "return " + expression;
  REQUIRE_MESSAGE(luaL_loadstring(L, code.c_str()) == LUA_OK, lua_tostring(L, -1));
  const int status = lua.docall(0, 1);
  std::string error = status == LUA_OK ? "" : lua_tostring(L, -1);
  INFO(expression);
  REQUIRE_MESSAGE(status == LUA_OK, error);
  INFO(expression);
  REQUIRE_MESSAGE(lua_type(L, -1) == LUA_TNUMBER, "a number expected, got ", luaL_typename(L, -1));
  const double v = lua_tonumber(L, -1);
  lua_pop(L, 1);
  return v;
}

// The string an expression evaluates to (tostring of the value).
inline std::string eval_string(scripting::Interpreter& lua, const std::string& expression) {
  lua_State* L = lua.state();
  const std::string code = "return tostring(" + expression + ")";
  REQUIRE(luaL_loadstring(L, code.c_str()) == LUA_OK);
  const int status = lua.docall(0, 1);
  std::string v = lua_tostring(L, -1) ? lua_tostring(L, -1) : "";
  lua_pop(L, 1);
  INFO(expression);
  REQUIRE_MESSAGE(status == LUA_OK, v);
  return v;
}

// A small elastic 2D body (10 x 5 particles of 1 mm), as Lua statements defining `mat`,
// `body` and, with `sim`, `sim`.
inline const char* const kSmallBody = R"lua(
mat = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = 3e6, Gf = 3.0}
body = lpm.body{lattice = "square", spacing = 1e-3, box = {0, 0, 0.010, 0.005},
                thickness = 0.01, material = mat}
)lua";

// An elastic 3D body `cube` of 1 mm cells over box ("x0, y0, z0, x1, y1, z1" [m]) of a
// material `mat`, as two Lua statements.
inline std::string small_cube(const std::string& box) {
  return "mat = lpm.material{E = 32e9, nu = 0.25, rho = 2450}\n"
         "cube = lpm.body{lattice = 'cubic', spacing = 1e-3, box = {" +
         box + "}, material = mat}\n";
}

// small_cube with its lowest layer of cells along axis ("x", "y" or "z"), the set `face`,
// moving at -1 m/s along that axis.
inline std::string pushed_cube(const std::string& box, const std::string& axis) {
  return small_cube(box) + "face = cube:point_set(function(x, y, z) return " + axis +
         " < 1e-3 end)\ncube:velocity_bc(face, '" + axis + "', -1.0)\n";
}

struct Child {
  int status = -1;  // exit status
  std::string out, err;
};

inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs the lpm executable with args in dir, feeding `input` on stdin.
inline Child run_lpm(const std::vector<std::string>& args, const std::string& input = "",
                     const std::string& dir = "") {
  TempDir io;
  write_file(io / "in", input);
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on " " + string.
  std::string command = "cd ";
  for (const std::string& part : {shell_quote(dir.empty() ? io.path().string() : dir),
                                  std::string("&&"), shell_quote(LPM_BINARY)}) {
    command.append(part).push_back(' ');
  }
  for (const auto& a : args) command.append(shell_quote(a)).push_back(' ');
  command.append("< ").append(shell_quote(io / "in"));
  command.append(" > ").append(shell_quote(io / "out"));
  command.append(" 2> ").append(shell_quote(io / "err"));
  const int raw = std::system(command.c_str());
  Child c;
  c.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  c.out = read_file(io / "out");
  c.err = read_file(io / "err");
  return c;
}

inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace lpm::test

// A Lua 5.4 state with the standard libraries and the `lpm` module: runs case scripts and
// console lines the way lua.c does (docall with a traceback, chunk name "@path", Ctrl-C
// stops the running code), and keeps the command-line parameters for lpm.param.
#pragma once
#include <chrono>
#include <lua.hpp>
#include <string>
#include <utility>
#include <vector>

#include "engine/io/output_paths.hpp"
#include "scripting/lua_support.hpp"

namespace lpm::scripting {

struct InterpreterOptions {
  bool quiet = false;
  bool progress = false;                                    // draw the progress line on stderr
  bool console = false;                                     // sets lpm.console
  bool profile = false;                                     // --profile
  std::vector<std::pair<std::string, std::string>> params;  // name=value from the command line
  std::string restart;  // restart=FILE: a checkpoint (ScriptContext::restart_path)
};

class Interpreter {
 public:
  explicit Interpreter(InterpreterOptions options = {});
  ~Interpreter();
  Interpreter(const Interpreter&) = delete;
  Interpreter& operator=(const Interpreter&) = delete;

  lua_State* state() { return L_; }
  ScriptContext& context() { return ctx_; }

  // Runs a script file (chunk "@path"; its directory goes first on package.path). Returns
  // false and the message with its traceback on error. With export_locals (the console),
  // the locals of the script's main chunk become globals when it returns (a global of the
  // same name wins), so that `local sim = ...` is in reach.
  bool run_file(const std::string& path, std::string* error = nullptr, bool export_locals = false);
  // The names export_locals made global.
  const std::vector<std::string>& exported_locals() const;
  // Runs code under a chunk name ("=stdin", "@case.lua", ...).
  bool run_string(const std::string& code, const std::string& chunk_name,
                  std::string* error = nullptr);
  // lua.c's docall: calls the function below nargs arguments with message_handler, with
  // Ctrl-C armed; leaves nresults (or the error message) on the stack.
  int docall(int nargs, int nresults);

  // Parameters given on the command line that the script never asked for.
  std::vector<std::string> unused_parameters() const;
  // Names the script asked for (for "did you mean").
  std::vector<std::string> read_parameters() const;

 private:
  ScriptContext ctx_;
  lua_State* L_ = nullptr;
  // The script run_file runs: no output of the run may write it (output_paths.hpp).
  PathClaim script_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Parses "name=value"; false if it is not of that form (name: letters, digits, '_', '.').
bool parse_parameter(const std::string& text, std::pair<std::string, std::string>* out);

}  // namespace lpm::scripting

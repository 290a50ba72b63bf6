#include "scripting/interpreter.hpp"

#include <algorithm>
#include <chrono>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "scripting/bindings.hpp"

namespace lpm::scripting {

namespace {

lua_State* signalled_state = nullptr;  // the state docall runs (lua.c's globalL)

// lua.c's lstop/laction: stop the Lua code at its next instruction, from a signal handler.
void stop_hook(lua_State* L, lua_Debug*) {
  lua_sethook(L, nullptr, 0, 0);
  set_interrupt(false);  // the Lua error below reports it
  luaL_error(L, "interrupted!");
}

void on_sigint(int signal) {
  std::signal(signal, SIG_DFL);  // a second Ctrl-C kills the process
  set_interrupt(true);           // the run loop polls this between chunks of steps
  if (signalled_state != nullptr)
    lua_sethook(signalled_state, stop_hook, LUA_MASKCALL | LUA_MASKRET | LUA_MASKCOUNT, 1);
}

// The main chunk whose locals become globals when it returns (run_file with export_locals).
std::string export_source;
std::vector<std::string> exported;

void export_hook(lua_State* L, lua_Debug* ar) {
  if (ar->event != LUA_HOOKRET || !lua_getinfo(L, "S", ar)) return;
  if (std::strcmp(ar->what, "main") != 0 || export_source != ar->source) return;
  lua_sethook(L, nullptr, 0, 0);
  lua_pushglobaltable(L);
  for (int i = 1;; ++i) {
    const char* name = lua_getlocal(L, ar, i);  // pushes its value
    if (name == nullptr) break;
    if (name[0] == '(') {  // temporaries
      lua_pop(L, 1);
      continue;
    }
    lua_pushstring(L, name);
    if (lua_rawget(L, -3) == LUA_TNIL) {  // raw: no metamethod runs inside a hook
      lua_pop(L, 1);
      lua_pushstring(L, name);
      lua_insert(L, -2);
      lua_rawset(L, -3);
      exported.emplace_back(name);
    } else {
      lua_pop(L, 2);
    }
  }
  lua_pop(L, 1);
}

int panic(lua_State* L) {
  const char* msg = lua_tostring(L, -1);
  std::fprintf(stderr, "lpm: unprotected Lua error: %s\n", msg ? msg : "(not a string)");
  return 0;  // Lua aborts
}

}  // namespace

Interpreter::Interpreter(InterpreterOptions options) {
  ctx_.quiet = options.quiet;
  ctx_.progress = options.progress && !options.quiet;
  ctx_.console = options.console;
  ctx_.profile = options.profile;
  ctx_.started = start_;
  ctx_.params = std::move(options.params);
  ctx_.restart_path = std::move(options.restart);
  L_ = luaL_newstate();
  if (L_ == nullptr) throw lpm::Error("cannot create a Lua state (not enough memory)");
  lua_atpanic(L_, panic);
  *static_cast<ScriptContext**>(lua_getextraspace(L_)) = &ctx_;
  ctx_.main = L_;
  luaL_openlibs(L_);
  // The module is built in a protected call: registering can only fail for memory.
  lua_pushcfunction(L_, [](lua_State* L) -> int {
    luaL_requiref(
        L, "lpm",
        [](lua_State* S) -> int {
          push_lpm_module(S);
          return 1;
        },
        1);
    return 0;
  });
  if (lua_pcall(L_, 0, 0, 0) != LUA_OK) {
    const std::string msg = lua_tostring(L_, -1);
    lua_close(L_);
    throw lpm::Error("cannot set up the lpm module: " + msg);
  }
}

namespace {
// lpm --profile: the outermost lpm calls of the script by wall time (set-up and runs).
void print_call_times(const ScriptContext& ctx, double wall) {
  std::vector<std::pair<std::string, std::pair<double, long>>> calls(ctx.call_times.begin(),
                                                                     ctx.call_times.end());
  std::sort(calls.begin(), calls.end(),
            [](const auto& a, const auto& b) { return a.second.first > b.second.first; });
  double total = 0.0;
  for (const auto& c : calls) total += c.second.first;
  std::fprintf(stderr, "profile of the script's lpm calls (%.3f s of %.3f s wall; outermost "
                       "calls, callbacks included):\n", total, wall);
  for (const auto& [name, t] : calls)
    if (t.first >= 1e-3)
      std::fprintf(stderr, "  %-20s %10.3f s  %5.1f%%  x%ld\n", name.c_str(), t.first,
                   wall > 0 ? 100.0 * t.first / wall : 0.0, t.second);
  if (ctx.first_step_at >= 0)
    std::fprintf(stderr, "  before the first step   %.3f s (from the start of the script)\n", ctx.first_step_at);
}
}  // namespace

Interpreter::~Interpreter() {
  if (ctx_.profile)
    print_call_times(ctx_, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
  if (L_ != nullptr) {
    lua_close(L_);  // collects every userdata (their __gc release the registry references)
    ctx_.main = nullptr;
  }
}

int Interpreter::docall(int nargs, int nresults) {
  const int base = lua_gettop(L_) - nargs;
  lua_pushcfunction(L_, message_handler);
  lua_insert(L_, base);
  set_interrupt(false);
  lua_State* const saved = signalled_state;
  signalled_state = L_;
  auto* previous = std::signal(SIGINT, on_sigint);
  const int status = lua_pcall(L_, nargs, nresults, base);
  std::signal(SIGINT, previous == SIG_ERR ? SIG_DFL : previous);
  signalled_state = saved;
  lua_sethook(L_, nullptr, 0, 0);
  set_interrupt(false);
  lua_remove(L_, base);
  return status;
}

namespace {
std::string pop_message(lua_State* L) {
  const char* msg = lua_tostring(L, -1);
  std::string text = msg ? msg : "(error object is not a string)";
  lua_pop(L, 1);
  return text;
}
// Why the file at path is binary data rather than Lua source ("" when it reads as text, or
// cannot be read: the loader then says why). Lua text holds no NUL byte; the start of the
// file tells an HDF5 file (a run file or checkpoint given as the case) and compiled Lua.
std::string not_a_script(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return "";
  char head[4096];
  const std::size_t n = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  const std::string text(head, n);
  if (text.rfind("\x89HDF\r\n\x1a\n", 0) == 0)
    return "it is an HDF5 file: give the case's .lua file";
  if (text.rfind(LUA_SIGNATURE, 0) == 0) return "it is compiled Lua; lpm runs source only";
  const std::size_t nul = text.find('\0');
  if (nul != std::string::npos)
    return "it holds binary data: a NUL byte at offset " + std::to_string(nul);
  return "";
}
}  // namespace

const std::vector<std::string>& Interpreter::exported_locals() const { return exported; }

bool Interpreter::run_file(const std::string& path, std::string* error, bool export_locals) {
  ctx_.script_path = path;
  script_ = protect_input_path(path, "the case script being run");
  // Modules beside the case first: require "mylib" finds mylib.lua in the case's folder.
  const std::string dir = std::filesystem::path(path).parent_path().string();
  lua_getglobal(L_, "package");
  lua_getfield(L_, -1, "path");
  const std::string old_path = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "";
  lua_pop(L_, 1);
  const std::string prefix = dir.empty() ? "./?.lua;" : dir + "/?.lua;";
  lua_pushstring(L_, (prefix + old_path).c_str());
  lua_setfield(L_, -2, "path");
  lua_pop(L_, 1);
  // arg[0] is the script, as with the lua interpreter.
  lua_createtable(L_, 0, 1);
  lua_pushstring(L_, path.c_str());
  lua_rawseti(L_, -2, 0);
  lua_setglobal(L_, "arg");

  if (const std::string why = not_a_script(path); !why.empty()) {
    if (error) *error = path + ": not a Lua script (" + why + ")";
    return false;
  }
  int status = luaL_loadfilex(L_, path.c_str(), "t");
  if (status == LUA_OK && export_locals) {
    export_source = "@" + path;
    exported.clear();
    lua_sethook(L_, export_hook, LUA_MASKRET, 0);
  }
  if (status == LUA_OK) status = docall(0, 0);
  if (export_locals) lua_sethook(L_, nullptr, 0, 0);
  if (status != LUA_OK) {
    const std::string msg = restore_chunk_path(pop_message(L_), ctx_.script_path);
    if (error) *error = msg;
    return false;
  }
  return true;
}

bool Interpreter::run_string(const std::string& code, const std::string& chunk_name,
                             std::string* error) {
  int status = luaL_loadbufferx(L_, code.data(), code.size(), chunk_name.c_str(), "t");
  if (status == LUA_OK) status = docall(0, 0);
  if (status != LUA_OK) {
    const std::string msg = restore_chunk_path(pop_message(L_), ctx_.script_path);
    if (error) *error = msg;
    return false;
  }
  return true;
}

std::vector<std::string> Interpreter::unused_parameters() const {
  std::vector<std::string> unused;
  for (const auto& [name, value] : ctx_.params) {
    if (ctx_.params_read.count(name)) continue;
    if (std::find(unused.begin(), unused.end(), name) == unused.end()) unused.push_back(name);
  }
  return unused;
}

std::vector<std::string> Interpreter::read_parameters() const {
  return {ctx_.params_read.begin(), ctx_.params_read.end()};
}

bool parse_parameter(const std::string& text, std::pair<std::string, std::string>* out) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  const std::string name = text.substr(0, eq);
  if (std::isdigit(static_cast<unsigned char>(name[0]))) return false;
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.')) return false;
  if (out) *out = {name, text.substr(eq + 1)};
  return true;
}

}  // namespace lpm::scripting

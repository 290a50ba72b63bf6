// The Lua boundary's plumbing (docs/ARCHITECTURE.md): the per-state context, the exception
// firewall every binding runs behind, registry references held by RAII, protected calls
// from C++ into Lua, and argument readers that throw instead of longjmp-ing, so that no
// Lua error ever unwinds through a C++ frame with live objects.
#pragma once
#include <array>
#include <chrono>
#include <initializer_list>
#include <lua.hpp>
#include <memory>
#include <optional>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/types.hpp"

namespace lpm {
struct Checkpoint;
}

namespace lpm::scripting {

// What the bindings of one Lua state share. Owned by the Interpreter, it outlives the state;
// a pointer to it sits in the state's extra space (copied into every thread).
struct ScriptContext {
  lua_State* main = nullptr;
  // The thread running the innermost binding: callbacks from the engine run on it.
  lua_State* current = nullptr;
  bool quiet = false;     // no progress line, no summary print-out
  bool progress = false;  // progress line on stderr (a terminal, and not quiet)
  bool console = false;   // lpm.console
  bool profile = false;   // --profile: time every simulation's phases, print them at the end
  // --profile: wall time of each outermost lpm call by name (set-up included), and how often
  // it ran; calls made from inside another (a hook's sim:get inside sim:run) count in it.
  std::map<std::string, std::pair<double, long>> call_times;
  int call_depth = 0;
  // --profile: when the interpreter started, and how long after that the first time step of
  // any simulation began (< 0 until then): the set-up a user waits for.
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  double first_step_at = -1.0;
  std::string script_path;
  // Parameters from the command line, in order, and the names the script asked for.
  std::vector<std::pair<std::string, std::string>> params;
  std::set<std::string> params_read;
  int next_id = 1;  // identities of bodies and simulations
  int simulations = 0;  // lpm.simulation calls so far (the number --profile prints)
  // lpm run CASE restart=FILE: the checkpoint restores the simulation whose sim:output names
  // the file the checkpoint continues (read at the first sim:output).
  std::string restart_path;
  std::shared_ptr<Checkpoint> restart;
  bool restart_used = false;
};

inline ScriptContext* context(lua_State* L) {
  return *static_cast<ScriptContext**>(lua_getextraspace(L));
}

// A bad argument: raised as luaL_argerror(L, arg, message) once the C++ frames are gone.
class ArgError : public std::runtime_error {
 public:
  ArgError(int arg, const std::string& message) : std::runtime_error(message), arg_(arg) {}
  int arg() const { return arg_; }

 private:
  int arg_;
};

// An error in Lua code that C++ called (a predicate, boundary function or callback). Its
// message already names the script line and carries the traceback: raised as it is.
class LuaCallbackError : public lpm::Error {
 public:
  using lpm::Error::Error;
};

namespace detail {
// Runs fn(L) and turns any exception into a Lua error raised after the catch block:
// ArgError -> "bad argument #n to 'f' (...)"; LuaCallbackError -> its message as is;
// anything else -> "file:line: message" naming the script line of the call.
int run_guarded(lua_State* L, lua_CFunction fn);
}  // namespace detail

// The exception firewall: register guarded<f> instead of f.
template <lua_CFunction F>
int guarded(lua_State* L) {
  return detail::run_guarded(L, F);
}

// The message handler of lua.c: appends a traceback (unless the message has one already,
// which an error from a callback does) and turns non-string error objects into text.
int message_handler(lua_State* L);

// Lua names a chunk "@path" by its last LUA_IDSIZE - 4 characters, "...<tail>", in error
// positions and tracebacks. Puts the whole path back wherever such a tail belongs to `path`,
// so that a message names the script however long its path is.
std::string restore_chunk_path(std::string text, const std::string& path);

// Calls the function below its nargs arguments on top of the stack, through lua_pcall with
// message_handler; on error throws LuaCallbackError with the message and traceback.
void protected_call(lua_State* L, int nargs, int nresults);

// Throws lpm::Error when the stack cannot grow by n slots.
void ensure_stack(lua_State* L, int n);

// A Lua value held from C++ through a registry reference (luaL_ref), released when the
// holder is destroyed. Hold it only in objects owned by userdata of the same state, so it
// dies in a __gc, before the state closes.
class LuaRef {
 public:
  LuaRef(lua_State* L, int index);
  ~LuaRef();
  LuaRef(const LuaRef&) = delete;
  LuaRef& operator=(const LuaRef&) = delete;
  void push(lua_State* L) const { lua_rawgeti(L, LUA_REGISTRYINDEX, ref_); }
  // "case.lua:12" for a Lua function: where it was defined (for messages).
  const std::string& where() const { return where_; }

 private:
  ScriptContext* ctx_;
  int ref_;
  std::string where_;
};

// The type of the value at index as Lua's own messages name it (__name of userdata).
std::string type_name(lua_State* L, int index);
// "number expected, got string"
std::string expected(lua_State* L, int index, const std::string& what);

// Argument readers that throw ArgError.
double check_number(lua_State* L, int arg);
lua_Integer check_integer(lua_State* L, int arg);
std::string check_string(lua_State* L, int arg);
void check_function(lua_State* L, int arg);
void check_table(lua_State* L, int arg);
// Userdata of metatable `name`: the pointer to its block, or throws ArgError.
void* check_userdata(lua_State* L, int arg, const char* name);

// The closest of `names` to `word` when it is plausibly a typo ("" if none).
std::string closest_name(const std::string& word, const std::vector<std::string>& names);

// A table argument of named fields (lpm.body{...}). Unknown names are an error; every
// reader throws ArgError "field 'x': ... expected, got ...".
class Options {
 public:
  Options(lua_State* L, int arg, std::initializer_list<const char*> allowed);
  int arg() const { return arg_; }
  lua_State* lua() const { return L_; }
  // Pushes the raw field (possibly nil) and returns its Lua type.
  int push(const char* name) const;
  bool has(const char* name) const;
  double number(const char* name) const;
  std::optional<double> opt_number(const char* name) const;
  std::string string(const char* name) const;
  std::optional<std::string> opt_string(const char* name) const;
  std::optional<bool> opt_boolean(const char* name) const;
  // An array of numbers whose length is one of `sizes`.
  std::vector<double> numbers(const char* name, std::initializer_list<std::size_t> sizes) const;
  std::vector<std::string> strings(const char* name) const;
  // An axis name of a dim-D body (axis_from_string); `fallback` when the field is nil, if
  // given.
  int axis(const char* name, int dim, const char* fallback = nullptr) const;
  [[noreturn]] void fail(const char* name, const std::string& message) const;

 private:
  lua_State* L_;
  int arg_;
};

// Number array at `index` (a Lua sequence), n entries exactly; msg names it on error.
std::vector<double> read_numbers(lua_State* L, int index, int arg, const std::string& what,
                                 std::size_t n);

// Pushes a new array table of the values (1-based).
void push_array(lua_State* L, const double* values, Index n);

// t[key] = value for the table on top of the stack (a result table's fields).
inline void set_number(lua_State* L, const char* key, double value) {
  lua_pushnumber(L, value);
  lua_setfield(L, -2, key);
}
inline void set_integer(lua_State* L, const char* key, lua_Integer value) {
  lua_pushinteger(L, value);
  lua_setfield(L, -2, key);
}
inline void set_string(lua_State* L, const char* key, const std::string& value) {
  lua_pushstring(L, value.c_str());
  lua_setfield(L, -2, key);
}

// The start of a handle's __index(self, key) with its method table as upvalue 1: pushes the
// method named key, or nil for a key that is not a string, and returns true; returns false
// (stack unchanged) for a string key that names no method, i.e. a property to look up.
bool push_method(lua_State* L);

// Full userdata holding a std::unique_ptr<T>, with metatable `name`: created empty, so that
// a constructor that throws leaves a valid (empty) userdata for __gc.
template <class T>
std::unique_ptr<T>& new_handle(lua_State* L, const char* name, int user_values = 0) {
  void* block = lua_newuserdatauv(L, sizeof(std::unique_ptr<T>), user_values);
  auto* holder = new (block) std::unique_ptr<T>();
  luaL_setmetatable(L, name);
  return *holder;
}

// The object of a handle, or ArgError (also for a handle already collected).
template <class T>
T& check_handle(lua_State* L, int arg, const char* name) {
  auto* holder = static_cast<std::unique_ptr<T>*>(check_userdata(L, arg, name));
  if (!*holder) throw ArgError(arg, std::string(name) + " is no longer valid");
  return **holder;
}

// Idempotent __gc: destroys the object, leaves an empty holder.
template <class T>
int handle_gc(lua_State* L) {
  auto* holder = static_cast<std::unique_ptr<T>*>(lua_touserdata(L, 1));
  if (holder) holder->reset();
  return 0;
}

// Ctrl-C while a script runs: the Interpreter's SIGINT handler sets it (and stops Lua code
// with a hook, as lua.c does); the run loop polls it between chunks of steps, and the engine's
// set-up loops through engine/core/interrupt.hpp, whose flag this is.
bool interrupt_pending();
void set_interrupt(bool on);

// Formats a number the way Lua's %.14g does (messages), or with 6 digits (descriptions).
std::string format_number(double value);
std::string format_short(double value);

}  // namespace lpm::scripting

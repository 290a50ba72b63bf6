#include "scripting/lua_support.hpp"

#include "engine/core/interrupt.hpp"
#include "engine/model/boundary.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <new>

namespace lpm::scripting {

// The engine's request (engine/core/interrupt.hpp), so that set-up's loops see it too.
bool interrupt_pending() { return interrupt_requested(); }
void set_interrupt(bool on) { set_interrupt_requested(on); }

namespace detail {

// The message of the exception caught, kept outside the catch block: the Lua error is raised
// only after the exception object is destroyed (LOVE's runtime.h), so no longjmp skips a
// destructor. thread_local: each OS thread has its own states.
namespace {
thread_local std::string pending_message;
}

namespace {
// The name a guarded function was called by (lua_getinfo "n": the field or method name).
std::string called_name(lua_State* L) {
  lua_Debug ar;
  if (lua_getstack(L, 0, &ar) && lua_getinfo(L, "n", &ar) && ar.name) return ar.name;
  return "?";
}
}  // namespace

int run_guarded(lua_State* L, lua_CFunction fn) {
  ScriptContext* ctx = context(L);
  lua_State* const saved = ctx->current;
  ctx->current = L;
  enum { kNone, kArg, kRaw, kLocated } kind = kNone;
  int arg = 0;
  int results = 0;
  const bool timed = ctx->profile && ctx->call_depth == 0;
  const auto t0 = timed ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
  ++ctx->call_depth;
  try {
    results = fn(L);
  } catch (const Interrupted& e) {
    // Ctrl-C during an engine loop (set-up): acknowledged here as the run loop does, with the
    // hook that would stop the next Lua instruction, so that this message is the one shown.
    kind = kLocated;
    pending_message = e.what();
    set_interrupt(false);
    lua_sethook(ctx->main, nullptr, 0, 0);
    if (L != ctx->main) lua_sethook(L, nullptr, 0, 0);
  } catch (const ArgError& e) {
    kind = kArg;
    arg = e.arg();
    pending_message = e.what();
  } catch (const LuaCallbackError& e) {
    kind = kRaw;
    pending_message = e.what();
  } catch (const lpm::Error& e) {
    kind = kLocated;
    pending_message = e.what();
  } catch (const std::bad_alloc&) {
    kind = kLocated;
    pending_message = "not enough memory";
  } catch (const std::exception& e) {
    kind = kLocated;
    pending_message = std::string("internal error: ") + e.what();
  }
  --ctx->call_depth;
  if (timed) {
    auto& [seconds, calls] = ctx->call_times[called_name(L)];
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++calls;
  }
  ctx->current = saved;
  switch (kind) {
    case kNone:
      return results;
    case kArg:
      lua_pushstring(L, pending_message.c_str());
      return luaL_argerror(L, arg, lua_tostring(L, -1));
    case kRaw:
      lua_pushstring(L, pending_message.c_str());
      break;
    case kLocated:
      luaL_where(L, 1);  // the script line that called this binding
      lua_pushstring(L, pending_message.c_str());
      lua_concat(L, 2);
      break;
  }
  pending_message.clear();
  return lua_error(L);
}

}  // namespace detail

std::string restore_chunk_path(std::string text, const std::string& path) {
  for (std::size_t at = text.find("..."); at != std::string::npos; at = text.find("...", at + 3)) {
    const std::size_t tail = at + 3;
    const std::size_t end = text.find(':', tail);
    if (end == std::string::npos) break;
    const std::size_t n = end - tail;
    if (n == 0 || n >= path.size() || path.compare(path.size() - n, n, text, tail, n) != 0) continue;
    text.replace(at, end - at, path);
    at += path.size() - 3;
  }
  return text;
}

int message_handler(lua_State* L) {
  const char* msg = lua_tostring(L, 1);
  if (msg == nullptr) {  // an error object that is not a string
    if (luaL_callmeta(L, 1, "__tostring") && lua_type(L, -1) == LUA_TSTRING) return 1;
    // error({}) and the like carry no position: name the first Lua frame, as error("...")
    // would have (level 1 is the C function error itself).
    std::string where;
    lua_Debug ar;
    for (int level = 1; where.empty() && lua_getstack(L, level, &ar); ++level)
      if (lua_getinfo(L, "Sl", &ar) && ar.currentline > 0)
        where = std::string(ar.short_src) + ":" + std::to_string(ar.currentline) + ": ";
    msg = lua_pushfstring(L, "%s(error object is a %s value)", where.c_str(), luaL_typename(L, 1));
  }
  // An error from a callback already carries the traceback taken where it happened, which
  // covers the frames of this one too.
  if (std::strstr(msg, "\nstack traceback:") != nullptr) {
    lua_pushstring(L, msg);
    return 1;
  }
  luaL_traceback(L, L, msg, 1);
  return 1;
}

void ensure_stack(lua_State* L, int n) {
  if (!lua_checkstack(L, n)) throw lpm::Error("Lua stack overflow (callbacks nested too deeply)");
}

void protected_call(lua_State* L, int nargs, int nresults) {
  const int base = lua_gettop(L) - nargs;  // the function's slot
  ensure_stack(L, 2);
  lua_pushcfunction(L, message_handler);
  lua_insert(L, base);
  const int status = lua_pcall(L, nargs, nresults, base);
  lua_remove(L, base);
  if (status != LUA_OK) {
    const char* msg = lua_tostring(L, -1);
    std::string text = msg ? msg : "(error object is not a string)";
    lua_pop(L, 1);
    throw LuaCallbackError(text);
  }
}

LuaRef::LuaRef(lua_State* L, int index) : ctx_(context(L)) {
  lua_Debug ar;
  if (lua_type(L, index) == LUA_TFUNCTION) {
    lua_pushvalue(L, index);
    if (lua_getinfo(L, ">S", &ar) && ar.linedefined > 0)  // pops the function
      where_ = std::string(ar.short_src) + ":" + std::to_string(ar.linedefined);
  }
  lua_pushvalue(L, index);
  ref_ = luaL_ref(L, LUA_REGISTRYINDEX);
}

LuaRef::~LuaRef() {
  // Inside a binding (every __gc is one) on the thread that runs it; else on the main one.
  lua_State* L = ctx_->current ? ctx_->current : ctx_->main;
  if (L != nullptr) luaL_unref(L, LUA_REGISTRYINDEX, ref_);
}

std::string type_name(lua_State* L, int index) {
  index = lua_absindex(L, index);
  const int t = luaL_getmetafield(L, index, "__name");  // pushes nothing when absent
  if (t != LUA_TNIL) {
    std::string name = t == LUA_TSTRING ? lua_tostring(L, -1) : "";
    lua_pop(L, 1);
    if (!name.empty()) return name;
  }
  if (lua_type(L, index) == LUA_TLIGHTUSERDATA) return "light userdata";
  if (lua_type(L, index) == LUA_TNONE) return "no value";
  return luaL_typename(L, index);
}

std::string expected(lua_State* L, int index, const std::string& what) {
  return what + " expected, got " + type_name(L, index);
}

double check_number(lua_State* L, int arg) {
  int ok = 0;
  const double v = lua_tonumberx(L, arg, &ok);
  if (!ok || lua_type(L, arg) != LUA_TNUMBER) throw ArgError(arg, expected(L, arg, "number"));
  return v;
}

lua_Integer check_integer(lua_State* L, int arg) {
  int ok = 0;
  const lua_Integer v = lua_tointegerx(L, arg, &ok);
  if (!ok || lua_type(L, arg) != LUA_TNUMBER) {
    if (lua_type(L, arg) == LUA_TNUMBER)
      throw ArgError(arg, "number has no integer representation");
    throw ArgError(arg, expected(L, arg, "number"));
  }
  return v;
}

std::string check_string(lua_State* L, int arg) {
  if (lua_type(L, arg) != LUA_TSTRING) throw ArgError(arg, expected(L, arg, "string"));
  std::size_t len = 0;
  const char* s = lua_tolstring(L, arg, &len);
  return std::string(s, len);
}

void check_function(lua_State* L, int arg) {
  if (lua_type(L, arg) != LUA_TFUNCTION) throw ArgError(arg, expected(L, arg, "function"));
}

void check_table(lua_State* L, int arg) {
  if (lua_type(L, arg) != LUA_TTABLE) throw ArgError(arg, expected(L, arg, "table"));
}

void* check_userdata(lua_State* L, int arg, const char* name) {
  void* p = luaL_testudata(L, arg, name);
  if (p == nullptr) throw ArgError(arg, expected(L, arg, name));
  return p;
}

namespace {
// Optimal string alignment distance (Damerau-Levenshtein without repeated edits of a
// substring): insertions, deletions, substitutions and transpositions of two adjacent
// letters count 1 each, so "fiel" is one edit from "file" and "t_edn" from "t_end".
std::size_t edit_distance(const std::string& a, const std::string& b) {
  const std::size_t n = b.size();
  std::vector<std::size_t> before(n + 1), prev(n + 1), row(n + 1);  // rows i - 2, i - 1, i
  for (std::size_t j = 0; j <= n; ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    row[0] = i;
    for (std::size_t j = 1; j <= n; ++j) {
      row[j] =
          std::min({prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        row[j] = std::min(row[j], before[j - 2] + 1);
    }
    std::swap(before, prev);
    std::swap(prev, row);
  }
  return prev[n];
}
}  // namespace

std::string closest_name(const std::string& word, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(1, word.size() / 3) + 1;  // plausibly a typo
  for (const auto& n : names) {
    const std::size_t d = edit_distance(word, n);
    if (d < best_d) {
      best_d = d;
      best = n;
    }
  }
  return best;
}

// ---- Options ---------------------------------------------------------------------------

Options::Options(lua_State* L, int arg, std::initializer_list<const char*> allowed)
    : L_(L), arg_(lua_absindex(L, arg)) {
  check_table(L, arg_);
  std::vector<std::string> names(allowed.begin(), allowed.end());
  ensure_stack(L, 3);
  lua_pushnil(L);
  while (lua_next(L, arg_) != 0) {
    lua_pop(L, 1);  // the value; the key stays for lua_next
    if (lua_type(L, -1) != LUA_TSTRING) {
      const std::string key_type = luaL_typename(L, -1);
      lua_pop(L, 1);
      std::string fields;
      for (const auto& n : names) fields += (fields.empty() ? "" : ", ") + n;
      throw ArgError(
          arg_, "unexpected " + key_type + " key in an options table (fields: " + fields + ")");
    }
    const std::string key = lua_tostring(L, -1);
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      lua_pop(L, 1);
      std::string message = "unknown field '" + key + "'";
      const std::string guess = closest_name(key, names);
      if (!guess.empty()) message += " (did you mean '" + guess + "'?)";
      throw ArgError(arg_, message);
    }
  }
}

int Options::push(const char* name) const {
  ensure_stack(L_, 2);
  lua_pushstring(L_, name);
  return lua_rawget(L_, arg_);
}

bool Options::has(const char* name) const {
  const bool present = push(name) != LUA_TNIL;
  lua_pop(L_, 1);
  return present;
}

void Options::fail(const char* name, const std::string& message) const {
  throw ArgError(arg_, std::string("field '") + name + "': " + message);
}

std::optional<double> Options::opt_number(const char* name) const {
  const int t = push(name);
  if (t == LUA_TNIL) {
    lua_pop(L_, 1);
    return std::nullopt;
  }
  if (t != LUA_TNUMBER) {
    const std::string message = expected(L_, -1, "number");
    lua_pop(L_, 1);
    fail(name, message);
  }
  const double v = lua_tonumber(L_, -1);
  lua_pop(L_, 1);
  return v;
}

double Options::number(const char* name) const {
  const auto v = opt_number(name);
  if (!v) fail(name, "number expected, got nil");
  return *v;
}

std::optional<std::string> Options::opt_string(const char* name) const {
  const int t = push(name);
  if (t == LUA_TNIL) {
    lua_pop(L_, 1);
    return std::nullopt;
  }
  if (t != LUA_TSTRING) {
    const std::string message = expected(L_, -1, "string");
    lua_pop(L_, 1);
    fail(name, message);
  }
  std::size_t len = 0;
  const char* s = lua_tolstring(L_, -1, &len);
  std::string v(s, len);
  lua_pop(L_, 1);
  return v;
}

std::string Options::string(const char* name) const {
  auto v = opt_string(name);
  if (!v) fail(name, "string expected, got nil");
  return *v;
}

int Options::axis(const char* name, int dim, const char* fallback) const {
  const auto a = fallback ? std::optional<std::string>(opt_string(name).value_or(fallback))
                          : std::optional<std::string>(string(name));
  try {
    return axis_from_string(*a, dim);
  } catch (const Error& e) {
    fail(name, e.what());
  }
}

std::optional<bool> Options::opt_boolean(const char* name) const {
  const int t = push(name);
  if (t == LUA_TNIL) {
    lua_pop(L_, 1);
    return std::nullopt;
  }
  if (t != LUA_TBOOLEAN) {
    const std::string message = expected(L_, -1, "boolean");
    lua_pop(L_, 1);
    fail(name, message);
  }
  const bool v = lua_toboolean(L_, -1);
  lua_pop(L_, 1);
  return v;
}

std::vector<double> read_numbers(lua_State* L, int index, int arg, const std::string& what,
                                 std::size_t n) {
  index = lua_absindex(L, index);
  if (lua_type(L, index) != LUA_TTABLE)
    throw ArgError(arg, what + ": " + expected(L, index, "table"));
  const std::size_t len = lua_rawlen(L, index);
  if (len != n)
    throw ArgError(
        arg, what + ": " + std::to_string(n) + " numbers expected, got " + std::to_string(len));
  std::vector<double> v(n);
  ensure_stack(L, 2);
  for (std::size_t i = 0; i < n; ++i) {
    if (lua_rawgeti(L, index, static_cast<lua_Integer>(i + 1)) != LUA_TNUMBER) {
      const std::string message =
          what + ": entry " + std::to_string(i + 1) + ": " + expected(L, -1, "number");
      lua_pop(L, 1);
      throw ArgError(arg, message);
    }
    v[i] = lua_tonumber(L, -1);
    lua_pop(L, 1);
  }
  return v;
}

std::vector<double> Options::numbers(const char* name,
                                     std::initializer_list<std::size_t> sizes) const {
  const int t = push(name);
  if (t != LUA_TTABLE) {
    const std::string message = expected(L_, -1, "table of numbers");
    lua_pop(L_, 1);
    fail(name, message);
  }
  const std::size_t len = lua_rawlen(L_, -1);
  if (std::find(sizes.begin(), sizes.end(), len) == sizes.end()) {
    lua_pop(L_, 1);
    std::string allowed;
    for (std::size_t s : sizes) allowed += (allowed.empty() ? "" : " or ") + std::to_string(s);
    fail(name, allowed + " numbers expected, got " + std::to_string(len));
  }
  std::vector<double> v;
  try {
    v = read_numbers(L_, -1, arg_, std::string("field '") + name + "'", len);
  } catch (...) {
    lua_pop(L_, 1);
    throw;
  }
  lua_pop(L_, 1);
  return v;
}

std::vector<std::string> Options::strings(const char* name) const {
  const int t = push(name);
  if (t != LUA_TTABLE) {
    const std::string message = expected(L_, -1, "table of strings");
    lua_pop(L_, 1);
    fail(name, message);
  }
  std::vector<std::string> v;
  const std::size_t len = lua_rawlen(L_, -1);
  for (std::size_t i = 1; i <= len; ++i) {
    if (lua_rawgeti(L_, -1, static_cast<lua_Integer>(i)) != LUA_TSTRING) {
      const std::string message = "entry " + std::to_string(i) + ": " + expected(L_, -1, "string");
      lua_pop(L_, 2);
      fail(name, message);
    }
    v.emplace_back(lua_tostring(L_, -1));
    lua_pop(L_, 1);
  }
  lua_pop(L_, 1);
  return v;
}

bool push_method(lua_State* L) {
  if (lua_type(L, 2) != LUA_TSTRING) {
    lua_pushnil(L);
    return true;
  }
  lua_pushvalue(L, 2);
  if (lua_rawget(L, lua_upvalueindex(1)) != LUA_TNIL) return true;
  lua_pop(L, 1);
  return false;
}

void push_array(lua_State* L, const double* values, Index n) {
  ensure_stack(L, 2);
  lua_createtable(L, static_cast<int>(n), 0);
  for (Index i = 0; i < n; ++i) {
    lua_pushnumber(L, values[i]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
}

std::string format_number(double value) {
  if (std::isnan(value)) return "nan";  // not "-nan", whatever the sign bit
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.14g", value);
  return buf;
}

std::string format_short(double value) {
  if (std::isnan(value)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", value);
  return buf;
}

}  // namespace lpm::scripting

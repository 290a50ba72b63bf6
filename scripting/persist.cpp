#include "scripting/persist.hpp"

#include <cmath>
#include <cstdio>
#include <set>

#include "engine/core/types.hpp"
#include "scripting/lua_support.hpp"

namespace lpm::scripting {

namespace {

void put_number(lua_State* L, int idx, std::string& out) {
  char buf[64];
  if (lua_isinteger(L, idx)) {
    const lua_Integer v = lua_tointeger(L, idx);
    if (v == LUA_MININTEGER)
      out += "(-9223372036854775807-1)";
    else
      std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v)), out += buf;
    return;
  }
  const double v = lua_tonumber(L, idx);
  if (std::isnan(v)) {
    out += "(0/0)";
  } else if (std::isinf(v)) {
    out += v > 0 ? "(1/0)" : "(-1/0)";
  } else {
    std::snprintf(buf, sizeof buf, "%a", v);  // exact: Lua reads hexadecimal floats
    out += '(';
    out += buf;
    out += ')';
  }
}

void put_string(const char* s, std::size_t n, std::string& out) {
  out += '"';
  char buf[8];
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 32 || c >= 127 || c == '"' || c == '\\') {
      std::snprintf(buf, sizeof buf, "\\%03u", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  out += '"';
}

std::string key_text(lua_State* L, int idx) {
  if (lua_type(L, idx) == LUA_TSTRING) return std::string(".") + lua_tostring(L, idx);
  if (lua_type(L, idx) == LUA_TNUMBER) {
    lua_pushvalue(L, idx);  // lua_tostring converts in place: a copy keeps lua_next working
    std::string s = std::string("[") + lua_tostring(L, -1) + "]";
    lua_pop(L, 1);
    return s;
  }
  return std::string("[") + luaL_typename(L, idx) + "]";
}

void put_value(lua_State* L, int idx, const std::string& path, std::set<const void*>& open,
               std::string& out);

void put_table(lua_State* L, int idx, const std::string& path, std::set<const void*>& open,
               std::string& out) {
  idx = lua_absindex(L, idx);
  const void* self = lua_topointer(L, idx);
  if (!open.insert(self).second)
    throw Error(path + " refers back to a table that contains it (a cycle): it cannot be saved");
  if (!lua_checkstack(L, 4)) throw Error("Lua stack overflow saving " + path);
  out += '{';
  lua_pushnil(L);
  while (lua_next(L, idx) != 0) {
    const int kt = lua_type(L, -2);
    const std::string at = path + key_text(L, -2);
    if (kt != LUA_TNUMBER && kt != LUA_TSTRING && kt != LUA_TBOOLEAN) {
      lua_pop(L, 2);
      throw Error(at + ": a " + std::string(lua_typename(L, kt)) + " key cannot be saved");
    }
    out += '[';
    put_value(L, -2, at, open, out);
    out += "]=";
    put_value(L, -1, at, open, out);
    out += ',';
    lua_pop(L, 1);
  }
  out += '}';
  open.erase(self);
}

void put_value(lua_State* L, int idx, const std::string& path, std::set<const void*>& open,
               std::string& out) {
  switch (lua_type(L, idx)) {
    case LUA_TNUMBER: put_number(L, idx, out); break;
    case LUA_TBOOLEAN: out += lua_toboolean(L, idx) ? "true" : "false"; break;
    case LUA_TSTRING: {
      std::size_t n = 0;
      const char* s = lua_tolstring(L, idx, &n);
      put_string(s, n, out);
      break;
    }
    case LUA_TTABLE: put_table(L, idx, path, open, out); break;
    default:
      throw Error(path + ": a " + std::string(luaL_typename(L, idx)) +
                  " cannot be saved in a checkpoint (numbers, strings, booleans and tables can)");
  }
}

// target (absolute index) := source (absolute index), in place.
void fill(lua_State* L, int target, int source) {
  if (!lua_checkstack(L, 6)) throw Error("Lua stack overflow restoring a table");
  // Keys of target that source lacks go first (collected, then removed: no assignment of
  // new keys during lua_next).
  lua_newtable(L);
  const int stale = lua_gettop(L);
  lua_Integer n = 0;
  lua_pushnil(L);
  while (lua_next(L, target) != 0) {
    lua_pop(L, 1);
    lua_pushvalue(L, -1);
    if (lua_rawget(L, source) == LUA_TNIL) {
      lua_pushvalue(L, -2);
      lua_rawseti(L, stale, ++n);
    }
    lua_pop(L, 1);
  }
  for (lua_Integer i = 1; i <= n; ++i) {
    lua_rawgeti(L, stale, i);
    lua_pushnil(L);
    lua_rawset(L, target);
  }
  lua_pop(L, 1);
  lua_pushnil(L);
  while (lua_next(L, source) != 0) {  // key at -2, value at -1
    lua_pushvalue(L, -2);
    const bool both_tables = lua_rawget(L, target) == LUA_TTABLE && lua_type(L, -2) == LUA_TTABLE;
    if (both_tables) {
      fill(L, lua_absindex(L, -1), lua_absindex(L, -2));
      lua_pop(L, 2);
    } else {
      lua_pop(L, 1);
      lua_pushvalue(L, -2);
      lua_insert(L, -2);  // key, key, value
      lua_rawset(L, target);
    }
  }
}

}  // namespace

std::string save_table(lua_State* L, int idx, const std::string& name) {
  std::set<const void*> open;
  std::string out;
  put_table(L, idx, name, open, out);
  return out;
}

void load_table_into(lua_State* L, int idx, const std::string& text, const std::string& name) {
  idx = lua_absindex(L, idx);
  ensure_stack(L, 4);
  const std::string chunk = "return " + text;
  if (luaL_loadbufferx(L, chunk.data(), chunk.size(), ("=" + name).c_str(), "t") != LUA_OK) {
    const std::string message = lua_tostring(L, -1);
    lua_pop(L, 1);
    throw Error("cannot read the saved table '" + name + "': " + message);
  }
  lua_newtable(L);  // an empty environment: the text holds constants only
  lua_setupvalue(L, -2, 1);
  if (lua_pcall(L, 0, 1, 0) != LUA_OK || !lua_istable(L, -1)) {
    const std::string message = lua_isstring(L, -1) ? lua_tostring(L, -1) : "not a table";
    lua_pop(L, 1);
    throw Error("cannot read the saved table '" + name + "': " + message);
  }
  fill(L, idx, lua_gettop(L));
  lua_pop(L, 1);
}

}  // namespace lpm::scripting

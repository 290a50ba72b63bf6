// Lua tables saved in checkpoints (sim:persist, docs/lua-api.md): a table of numbers,
// strings, booleans and nested tables becomes a Lua constructor, "{[k]=v,...}", with floats
// in hexadecimal ("%a"), so that reading it back gives the same doubles bit for bit (NaN and
// infinities as 0/0, 1/0). Functions, userdata and cycles cannot be saved: an error names the
// key.
#pragma once
#include <string>

#include <lua.hpp>

namespace lpm::scripting {

// The table at idx as a constructor expression. Throws lpm::Error naming the key path
// (e.g. "rec.x[3]") of a value that cannot be saved.
std::string save_table(lua_State* L, int idx, const std::string& name);
// Reads text (from save_table) and makes the table at idx equal to it in place: keys not in
// the text are removed, nested tables present on both sides are filled in place (so other
// references to them see the restored values), everything else is assigned.
void load_table_into(lua_State* L, int idx, const std::string& text, const std::string& name);

}  // namespace lpm::scripting

#include "scripting/console.hpp"

#include <readline/history.h>
#include <readline/readline.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace lpm::scripting {

namespace {

// How the console shows a value: tables one level deep, long arrays shortened; everything
// else as tostring does. In Lua, so that a failing __tostring is an ordinary Lua error.
const char* const kFormatter = R"lua(
local function render(v, depth)
  local t = type(v)
  if t == "string" then return depth == 0 and v or string.format("%q", v) end
  if t ~= "table" then return tostring(v) end
  local mt = getmetatable(v)
  if mt ~= nil and (type(mt) ~= "table" or mt.__tostring or mt.__name) then return tostring(v) end
  if depth >= 2 then return "{...}" end
  local n = rawlen(v)
  local parts = {}
  local shown = n <= 12 and n or 6
  for i = 1, shown do parts[#parts + 1] = render(rawget(v, i), depth + 1) end
  if shown < n then parts[#parts + 1] = "... (" .. n .. " entries)" end
  local keys = {}
  for k in next, v do
    if not (math.type(k) == "integer" and k >= 1 and k <= n) then keys[#keys + 1] = k end
  end
  table.sort(keys, function(a, b) return tostring(a) < tostring(b) end)
  for i, k in ipairs(keys) do
    if i > 20 then parts[#parts + 1] = "... (" .. #keys .. " keys)"; break end
    local name = type(k) == "string" and k:match("^[%a_][%w_]*$") and k
                 or "[" .. render(k, depth + 1) .. "]"
    parts[#parts + 1] = name .. " = " .. render(rawget(v, k), depth + 1)
  end
  return "{" .. table.concat(parts, ", ") .. "}"
end
return function(...)
  local out = {}
  for i = 1, select("#", ...) do out[i] = render((select(i, ...)), 0) end
  return table.concat(out, "\t")
end
)lua";

const char* const kFormatterKey = "lpm.console.formatter";

lua_State* completion_state = nullptr;

// ---- input -------------------------------------------------------------------------------

class LineReader {
 public:
  explicit LineReader(const ConsoleOptions& o) : options_(o) {}
  // false at end of input.
  bool read(bool first, std::string* line) {
    if (options_.interactive) {
      char* text = readline(first ? "> " : ">> ");
      if (text == nullptr) return false;
      *line = text;
      std::free(text);
      return true;
    }
    char* buffer = nullptr;
    std::size_t capacity = 0;
    const ssize_t n = getline(&buffer, &capacity, options_.input);
    if (n < 0) {
      std::free(buffer);
      return false;
    }
    line->assign(buffer, static_cast<std::size_t>(n));
    std::free(buffer);
    while (!line->empty() && (line->back() == '\n' || line->back() == '\r')) line->pop_back();
    return true;
  }

 private:
  const ConsoleOptions& options_;
};

bool incomplete(lua_State* L, int status) {
  if (status != LUA_ERRSYNTAX) return false;
  std::size_t len = 0;
  const char* msg = lua_tolstring(L, -1, &len);
  constexpr std::size_t mark = sizeof("<eof>") - 1;
  return msg && len >= mark && std::strcmp(msg + len - mark, "<eof>") == 0;
}

// Reads one input (several lines for an unfinished statement) and compiles it: a function
// on the stack and LUA_OK, a message and an error status, or -1 at end of input.
int load_input(lua_State* L, LineReader& reader, std::string* entry) {
  std::string line;
  if (!reader.read(true, &line)) return -1;
  if (!line.empty() && line[0] == '=') line = "return " + line.substr(1);  // as lua.c
  // A bare expression: its values are printed.
  const std::string with_return = "return " + line + ";";
  if (luaL_loadbuffer(L, with_return.data(), with_return.size(), "=stdin") == LUA_OK) {
    *entry = line;
    return LUA_OK;
  }
  lua_pop(L, 1);
  std::string code = line;
  for (;;) {
    const int status = luaL_loadbuffer(L, code.data(), code.size(), "=stdin");
    if (!incomplete(L, status)) {
      *entry = code;
      return status;
    }
    lua_pop(L, 1);
    std::string more;
    if (!reader.read(false, &more)) {  // end of input inside a statement: report it
      const int final_status = luaL_loadbuffer(L, code.data(), code.size(), "=stdin");
      *entry = code;
      return final_status;
    }
    code += "\n" + more;
    // Unlike lua.c, an expression spread over lines prints its value too.
    const std::string joined = "return " + code + ";";
    if (luaL_loadbuffer(L, joined.data(), joined.size(), "=stdin") == LUA_OK) {
      *entry = code;
      return LUA_OK;
    }
    lua_pop(L, 1);
  }
}

void print_results(lua_State* L, int first, std::FILE* out, std::FILE* err) {
  const int n = lua_gettop(L) - first + 1;
  if (n <= 0) return;
  if (!lua_checkstack(L, 2)) return;
  lua_getfield(L, LUA_REGISTRYINDEX, kFormatterKey);
  lua_insert(L, first);
  if (lua_pcall(L, n, 1, 0) != LUA_OK) {
    std::fprintf(err, "error printing the result: %s\n", lua_tostring(L, -1));
  } else {
    std::size_t len = 0;
    const char* text = lua_tolstring(L, -1, &len);
    if (text) {
      std::fwrite(text, 1, len, out);
      std::fputc('\n', out);
    }
  }
  lua_pop(L, 1);
  std::fflush(out);
}

// ---- completion --------------------------------------------------------------------------

// Names in reach of the text before the cursor: globals, or the keys of the table (or the
// methods of the userdata) that a dotted prefix leads to. Raw access only: no metamethod
// runs from inside readline.
std::vector<std::string> completion_candidates(const std::string& text, bool* method) {
  std::vector<std::string> names;
  lua_State* L = completion_state;
  if (L == nullptr || !lua_checkstack(L, 8)) return names;
  const int top = lua_gettop(L);
  lua_pushglobaltable(L);
  std::size_t start = 0;
  *method = false;
  for (;;) {
    const std::size_t sep = text.find_first_of(".:", start);
    if (sep == std::string::npos) break;
    const std::string key = text.substr(start, sep - start);
    *method = text[sep] == ':';
    // Step into the table, or into a userdata's methods.
    if (lua_type(L, -1) == LUA_TTABLE) {
      lua_pushlstring(L, key.data(), key.size());
      lua_rawget(L, -2);
    } else {
      lua_pushnil(L);
    }
    if (lua_type(L, -1) == LUA_TUSERDATA || (lua_type(L, -1) == LUA_TTABLE && *method)) {
      if (lua_getmetatable(L, -1)) {
        lua_pushliteral(L, "__index");
        lua_rawget(L, -2);
        if (lua_type(L, -1) == LUA_TFUNCTION && lua_getupvalue(L, -1, 1) == nullptr) lua_pushnil(L);
      } else {
        lua_pushnil(L);
      }
    }
    start = sep + 1;
  }
  if (lua_type(L, -1) == LUA_TTABLE) {
    const std::string prefix = text.substr(start);
    lua_pushnil(L);
    while (lua_next(L, -2) != 0) {
      lua_pop(L, 1);
      if (lua_type(L, -1) == LUA_TSTRING) {
        const std::string name = lua_tostring(L, -1);
        if (name.rfind(prefix, 0) == 0 && name.rfind("__", 0) != 0)
          names.push_back(text.substr(0, start) + name);
      }
    }
  }
  lua_settop(L, top);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

std::vector<std::string> completion_list;

char* completion_generator(const char*, int state) {
  if (static_cast<std::size_t>(state) >= completion_list.size()) return nullptr;
  return strdup(completion_list[state].c_str());
}

char** complete(const char* text, int, int) {
  rl_attempted_completion_over = 1;  // no file names
  bool method = false;
  completion_list = completion_candidates(text, &method);
  return rl_completion_matches(text, completion_generator);
}

}  // namespace

int run_console(Interpreter& interpreter, const ConsoleOptions& options) {
  lua_State* L = interpreter.state();
  lua_settop(L, 0);
  if (luaL_loadstring(L, kFormatter) != LUA_OK || lua_pcall(L, 0, 1, 0) != LUA_OK) {
    std::fprintf(options.errors, "lpm: console formatter: %s\n", lua_tostring(L, -1));
    return 1;
  }
  lua_setfield(L, LUA_REGISTRYINDEX, kFormatterKey);

  if (options.interactive) {
    rl_readline_name = "lpm";
    rl_basic_word_break_characters = const_cast<char*>(" \t\n\"'`@$><=;|&{(,+-*/%^#~[]");
    rl_attempted_completion_function = complete;
    completion_state = L;
    using_history();
    if (!options.history_file.empty()) read_history(options.history_file.c_str());
    std::fprintf(options.output,
                 "lpm %s console (%s). Ctrl-D leaves; a bare expression prints its value.\n",
                 LPM_VERSION, LUA_RELEASE);
    std::fflush(options.output);
  }
  LineReader reader(options);
  int failures = 0;
  for (;;) {
    lua_settop(L, 0);
    std::string entry;
    int status = load_input(L, reader, &entry);
    if (status == -1) break;
    if (options.interactive && !entry.empty()) add_history(entry.c_str());
    if (status == LUA_OK) status = interpreter.docall(0, LUA_MULTRET);
    if (status == LUA_OK) {
      print_results(L, 1, options.output, options.errors);
    } else {
      ++failures;
      const char* msg = lua_tostring(L, -1);
      std::fflush(options.output);
      std::fprintf(options.errors, "%s\n", msg ? msg : "(error object is not a string)");
      std::fflush(options.errors);
    }
  }
  lua_settop(L, 0);
  if (options.interactive) {
    std::fputc('\n', options.output);
    if (!options.history_file.empty()) {
      write_history(options.history_file.c_str());
      history_truncate_file(options.history_file.c_str(), 1000);
    }
    completion_state = nullptr;
  }
  return failures;
}

}  // namespace lpm::scripting

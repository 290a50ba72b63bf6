#include "scripting/console.hpp"

#include <readline/history.h>
#include <readline/readline.h>

#include <signal.h>
#include <unistd.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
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

// help() and help(obj): what there is to call. For a handle, its methods and properties
// (from its metatable's method table, as Tab completion finds them); for a table, its keys.
const char* const kHelpChunk = R"lua(
local function names_of(t)
  local out = {}
  for k, v in pairs(t) do
    if type(k) == "string" and k:sub(1, 2) ~= "__" then out[#out + 1] = k .. (type(v) == "function" and "()" or "") end
  end
  table.sort(out)
  return table.concat(out, "  ")
end
return function(obj)
  if obj == nil then
    print("lpm console. A bare expression prints its value; an unfinished statement continues on a '>>' line.")
    print("  help(obj)   what obj offers, e.g. help(lpm), help(sim), help(body)")
    print("  Tab         completes names, fields and methods (sim:<Tab>)")
    print("  Ctrl-C      drops the line being typed; during sim:run it stops the run")
    print("  exit, quit, Ctrl-D   leave")
    print("lpm: " .. names_of(lpm))
    print("The API: docs/lua-api.md")
    return
  end
  local t = type(obj)
  if t == "table" then print(names_of(obj)) return end
  if t == "userdata" then
    local mt = debug and debug.getmetatable(obj)  -- the handles protect getmetatable
    local index = type(mt) == "table" and rawget(mt, "__index")
    local methods = type(index) == "table" and index or (type(index) == "function" and select(2, debug.getupvalue(index, 1)))
    print(tostring(obj))
    if type(methods) == "table" then print("methods: " .. names_of(methods)) end
    local props = mt and rawget(mt, "__properties")
    if type(props) == "table" then print("properties: " .. names_of(props)) end
    return
  end
  print(t .. ": " .. tostring(obj))
end
)lua";

lua_State* completion_state = nullptr;

// ---- input -------------------------------------------------------------------------------

// Ctrl-C at the prompt: the handler only records it; the terminal read() then fails with
// EINTR (no SA_RESTART), and readline's own getc would read on. This one instead empties
// the line and returns Enter, so readline returns at once; the line is dropped and a fresh
// prompt shown, also in a ">>" continuation. (During a run, Interpreter::docall installs
// its own handler, which interrupts the run.)
volatile sig_atomic_t prompt_interrupted = 0;
void on_prompt_sigint(int) { prompt_interrupted = 1; }
int interruptible_getc(FILE* in) {
  for (;;) {
    if (prompt_interrupted) {
      rl_replace_line("", 0);
      return '\n';
    }
    unsigned char c = 0;
    const ssize_t n = ::read(fileno(in), &c, 1);
    if (n == 1) return c;
    if (n == 0) return EOF;
    if (errno != EINTR) return EOF;
  }
}

enum class Read { Line, End, Interrupted };

class LineReader {
 public:
  explicit LineReader(const ConsoleOptions& o) : options_(o) {}
  Read read(bool first, std::string* line) {
    if (options_.interactive) {
      struct sigaction sa {}, previous {};
      sa.sa_handler = on_prompt_sigint;
      sigemptyset(&sa.sa_mask);
      sa.sa_flags = 0;  // no SA_RESTART: the terminal read must see EINTR
      prompt_interrupted = 0;
      sigaction(SIGINT, &sa, &previous);
      char* text = readline(first ? "> " : ">> ");
      sigaction(SIGINT, &previous, nullptr);
      if (prompt_interrupted) {
        std::free(text);
        std::fputs("^C\n", options_.output);
        std::fflush(options_.output);
        return Read::Interrupted;
      }
      if (text == nullptr) return Read::End;
      *line = text;
      std::free(text);
      return Read::Line;
    }
    char* buffer = nullptr;
    std::size_t capacity = 0;
    const ssize_t n = getline(&buffer, &capacity, options_.input);
    if (n < 0) {
      std::free(buffer);
      return Read::End;
    }
    line->assign(buffer, static_cast<std::size_t>(n));
    std::free(buffer);
    while (!line->empty() && (line->back() == '\n' || line->back() == '\r')) line->pop_back();
    return Read::Line;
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

constexpr int kEndOfInput = -1, kDropped = -2, kLeave = -3, kHelpWord = -4;

// Reads one input (several lines for an unfinished statement) and compiles it: a function
// on the stack and LUA_OK, a message and an error status, kEndOfInput, kDropped (Ctrl-C),
// or the console words kLeave (exit, quit) and kHelpWord (help).
int load_input(lua_State* L, LineReader& reader, std::string* entry) {
  std::string line;
  const Read r = reader.read(true, &line);
  if (r == Read::End) return kEndOfInput;
  if (r == Read::Interrupted) return kDropped;
  {
    std::string word = line;
    word.erase(0, word.find_first_not_of(" \t"));
    word.erase(word.find_last_not_of(" \t;") + 1);
    *entry = line;
    if (word == "exit" || word == "quit" || word == "exit()" || word == "quit()") return kLeave;
    if (word == "help") return kHelpWord;
  }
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
    const Read rm = reader.read(false, &more);
    if (rm == Read::Interrupted) return kDropped;
    if (rm == Read::End) {  // end of input inside a statement: report it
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
    if (lua_type(L, -1) == LUA_TUSERDATA && !*method) {  // obj. : the handle's properties
      if (lua_getmetatable(L, -1)) {
        lua_pushliteral(L, "__properties");
        lua_rawget(L, -2);
      } else {
        lua_pushnil(L);
      }
    } else if (lua_type(L, -1) == LUA_TUSERDATA || (lua_type(L, -1) == LUA_TTABLE && *method)) {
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
  if (luaL_loadstring(L, kHelpChunk) != LUA_OK || lua_pcall(L, 0, 1, 0) != LUA_OK) {
    std::fprintf(options.errors, "lpm: console help: %s\n", lua_tostring(L, -1));
    return 1;
  }
  lua_setglobal(L, "help");

  if (options.interactive) {
    rl_readline_name = "lpm";
    rl_basic_word_break_characters = const_cast<char*>(" \t\n\"'`@$><=;|&{(,+-*/%^#~[]");
    rl_attempted_completion_function = complete;
    completion_state = L;
    using_history();
    rl_catch_signals = 0;  // SIGINT at the prompt is ours (LineReader::read)
    rl_getc_function = interruptible_getc;
    if (!options.history_file.empty()) {
      read_history(options.history_file.c_str());
      // History is appended entry by entry (append_history needs the file to exist), so a
      // console that dies keeps what was typed.
      struct stat st {};
      if (::stat(options.history_file.c_str(), &st) != 0) write_history(options.history_file.c_str());
    }
    std::fprintf(options.output,
                 "lpm %s console (%s). help lists what there is; exit, quit or Ctrl-D leaves.\n",
                 LPM_VERSION, LUA_RELEASE);
    std::fflush(options.output);
  }
  LineReader reader(options);
  int failures = 0;
  for (;;) {
    lua_settop(L, 0);
    std::string entry;
    int status = load_input(L, reader, &entry);
    if (status == kEndOfInput) break;
    if (status == kDropped) continue;
    if (options.interactive && !entry.empty()) {
      add_history(entry.c_str());
      if (!options.history_file.empty()) append_history(1, options.history_file.c_str());
    }
    if (status == kLeave) break;
    if (status == kHelpWord) {
      lua_getglobal(L, "help");
      status = interpreter.docall(0, 0);
      if (status == LUA_OK) continue;
    }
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
    if (!options.history_file.empty()) history_truncate_file(options.history_file.c_str(), 1000);
    completion_state = nullptr;
  }
  return failures;
}

}  // namespace lpm::scripting

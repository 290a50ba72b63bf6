// The interactive console, built the way lua.c builds its REPL: each line is tried as
// `return <line>` first (a bare expression prints its value), a statement whose parse error
// ends in <eof> keeps reading continuation lines, an error prints and the console goes on.
// On a terminal it reads through readline, with history and tab completion of names; piped
// input is read line by line without prompts.
#pragma once
#include <cstdio>
#include <string>

#include "scripting/interpreter.hpp"

namespace lpm::scripting {

struct ConsoleOptions {
  bool interactive = false;  // readline, prompts, banner, history file
  std::FILE* input = stdin;  // when not interactive
  std::FILE* output = stdout;
  std::FILE* errors = stderr;
  std::string history_file;  // interactive only; empty: no history file
};

// Runs until end of input. Returns the number of inputs that failed.
int run_console(Interpreter& interpreter, const ConsoleOptions& options);

}  // namespace lpm::scripting

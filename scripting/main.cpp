// The `lpm` executable: runs a Lua case, or opens the console on one.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/parallel.hpp"
#include "scripting/console.hpp"
#include "scripting/distributed.hpp"
#include "scripting/ensemble.hpp"
#include "scripting/interpreter.hpp"
#include "scripting/lua_support.hpp"
#include "scripting/retired_outputs.hpp"

namespace {

using lpm::scripting::ConsoleOptions;
using lpm::scripting::Interpreter;
using lpm::scripting::InterpreterOptions;

const char* const kUsage =
    "Usage:\n"
    "  lpm [options] run CASE.lua [name=value ...]      run a case\n"
    "  lpm [options] console [CASE.lua] [name=value ...] interactive Lua console\n"
    "  lpm [options] CASE.lua [name=value ...]          same as run\n"
    "  lpm [options] ensemble CASE.lua seeds=A-B [dir=DIR] [name=value ...]\n"
    "                                                   the case over seeds (docs/ensembles.md)\n"
    "  lpm --help | --version\n";

const char* const kHelp =
    "\n"
    "Options:\n"
    "  --threads N     threads for the engine (default: OMP_NUM_THREADS or every core, but\n"
    "                  one for the steps of a body under 50000 particles, 24000 in 3D;\n"
    "                  waiting threads sleep: OMP_WAIT_POLICY=passive unless set)\n"
    "  -q, --quiet     no progress line, no summary print-out\n"
    "  --allow-unused  a parameter the script never reads is a warning, not an error\n"
    "  --jobs N        ensemble: runs at a time (default 1), each on cores / N threads\n"
    "  --profile       time each phase of the step and the parts of each simulation's\n"
    "                  set-up; print them on stderr when it is collected, at the latest\n"
    "                  when the script ends (sim:profile() reads the phases), after the\n"
    "                  wall time of the script's outermost lpm calls by name\n"
    "  --              end of options\n"
    "\n"
    "Parameters name=value reach the script through lpm.param(name, default); a value\n"
    "that reads as a number is a number. A parameter the script never reads is reported\n"
    "by name when the script ends and makes the exit status non-zero (unless\n"
    "--allow-unused).\n"
    "\n"
    "restart=FILE is lpm's own: it continues a run from a checkpoint written by\n"
    "sim:output{checkpoint_every = ...} (docs/output.md). The simulation whose sim:output\n"
    "names the checkpoint's output file is restored there, and the file's series and\n"
    "frames continue where the checkpoint left them.\n"
    "\n"
    "The console runs CASE.lua first (with lpm.console = true), then reads Lua from the\n"
    "terminal (readline, history in ~/.lpm_history) or from piped input: a bare expression\n"
    "prints its value, an unfinished statement continues on the next line.\n"
    "\n"
    "Exit status: 0 on success; 1 on an error in the script or the engine, or an unused\n"
    "parameter (in a console fed by a pipe: any input that failed); 2 on a bad command line.\n"
    "The case API is described in docs/lua-api.md.\n";

int usage_error(const std::string& message) {
  std::fprintf(stderr, "lpm: %s\n%s(lpm --help for more)\n", message.c_str(), kUsage);
  return 2;
}

// restart=FILE names a checkpoint whose output no sim:output of the script opened: the run
// did not continue anything, which is an error (exit 1).
bool restart_used(lpm::scripting::Interpreter& interpreter) {
  const auto& ctx = interpreter.context();
  if (ctx.restart_path.empty() || ctx.restart_used) return true;
  std::fprintf(stderr,
               "lpm: restart=%s was not used: no sim:output of the script names the output file "
               "the checkpoint continues (checkpoints of sim:checkpoint without an output are "
               "restored with sim:restore in the script)\n",
               ctx.restart_path.c_str());
  return false;
}

// Reports parameters the script never read; true when that is an error.
bool report_unused(const Interpreter& interpreter, const std::string& script, bool allow,
                   bool warn_only) {
  const auto unused = interpreter.unused_parameters();
  const auto read = interpreter.read_parameters();
  for (const auto& name : unused) {
    std::string hint = lpm::scripting::closest_name(name, read);
    hint = hint.empty() ? "" : " (did you mean '" + hint + "'?)";
    std::fprintf(stderr, "lpm: %s: parameter '%s' was given but %s never reads it%s\n",
                 allow || warn_only ? "warning" : "error", name.c_str(), script.c_str(),
                 hint.c_str());
  }
  return !unused.empty() && !allow && !warn_only;
}

std::string history_path() {
  const char* home = std::getenv("HOME");
  return home && *home ? std::string(home) + "/.lpm_history" : "";
}


// The process defaults lpm starts with (docs/threads.md, docs/memory.md). Both are read by the C runtime and
// by libgomp when they are loaded, before main, so lpm sets them and starts itself again once;
// whatever the user set is kept.
//  - OMP_WAIT_POLICY=passive. OpenMP threads that wait for work spin by default (libgomp:
//    about 300000 polls before they sleep). On a machine whose cores are busy with other work
//    the spinning threads take the cycles the working one needs on a machine whose cores
//    other processes share (docs/threads.md). Kept when OMP_WAIT_POLICY or GOMP_SPINCOUNT
//    is set.
//  - GLIBC_TUNABLES glibc.malloc.hugetlb=1 (transparent huge pages for what malloc obtains),
//    mmap_max=0 and a large trim_threshold (freed blocks stay in the heap for the next
//    allocation). A 10^6-particle lattice touches gigabytes at set-up; with 4 KiB pages every
//    first touch is a page fault (1.5 M of them, 14 s of system time, for the 850k-particle 3D
//    compact tension), and glibc gives every block above 32 MiB back to the kernel when it
//    is freed, so the next one faults again. The 3D step's gathers also miss the TLB less.
//    Not added when GLIBC_TUNABLES sets any glibc.malloc tunable (GLIBC_TUNABLES=
//    glibc.malloc.hugetlb=0 runs with glibc's defaults; docs/memory.md measures both).
bool default_wait_policy() {
  if (std::getenv("OMP_WAIT_POLICY") || std::getenv("GOMP_SPINCOUNT")) return false;
  return setenv("OMP_WAIT_POLICY", "passive", 1) == 0;
}

bool default_malloc_tunables() {
  const char* given = std::getenv("GLIBC_TUNABLES");
  const std::string tunables = given ? given : "";
  if (tunables.find("glibc.malloc.") != std::string::npos) return false;  // the user's choice
  const std::string ours =
      "glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1099511627776";
  return setenv("GLIBC_TUNABLES", (tunables.empty() ? ours : tunables + ":" + ours).c_str(), 1) == 0;
}

void process_defaults(char** argv) {
  // Once: if the C runtime dropped a variable (a secure-mode process drops GLIBC_TUNABLES),
  // the restarted lpm would otherwise set it and start again, for ever.
  if (std::getenv("LPM_RESTARTED")) {
    unsetenv("LPM_RESTARTED");
    return;
  }
  const char* given = std::getenv("GLIBC_TUNABLES");
  const std::string users = given ? given : "";
  const bool wait = default_wait_policy();
  const bool malloc = default_malloc_tunables();
  if (!(wait || malloc) || setenv("LPM_RESTARTED", "1", 1) != 0) return;
  execv("/proc/self/exe", argv);  // returns only on failure: run as is
  unsetenv("LPM_RESTARTED");
  // Not in effect in this process: the user's value again, so that nothing (the heap
  // warming, heap.hpp; child processes) takes them for lpm's.
  if (malloc) {
    if (given)
      setenv("GLIBC_TUNABLES", users.c_str(), 1);
    else
      unsetenv("GLIBC_TUNABLES");
  }
}

// The command line, parsed: options, the command and its script, the name=value parameters.
struct CommandLine {
  bool quiet = false, allow_unused = false, profile = false;
  int threads = 0, jobs = 0;
  std::string command, script;
  std::vector<std::string> parameters;
  int exit = -1;  // >= 0: exit with this status now (--help, --version, a usage error)
};

int parse_threads(const std::string& value, int* threads) {
  char* end = nullptr;
  const long n = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || n < 1 || n > 4096)
    return usage_error("--threads needs a whole number >= 1, got '" + value + "'");
  *threads = static_cast<int>(n);
  return -1;
}

// " (did you mean '--threads'?)" for a mistyped option, by its name before any '='.
std::string option_hint(const std::string& option) {
  static const std::vector<std::string> options{"--threads", "--quiet", "--allow-unused",
                                                "--profile", "--help",  "--version"};
  const std::string guess =
      lpm::scripting::closest_name(option.substr(0, option.find('=')), options);
  return guess.empty() ? "" : " (did you mean '" + guess + "'?)";
}

// Options anywhere on the line (until "--"); the rest in order.
CommandLine parse_command_line(int argc, char** argv) {
  CommandLine c;
  bool end_of_options = false;
  std::vector<std::string> positional;
  for (int i = 1; i < argc && c.exit < 0; ++i) {
    const std::string a = argv[i];
    if (end_of_options || a.size() < 2 || a[0] != '-') {
      positional.push_back(a);
    } else if (a == "--") {
      end_of_options = true;
    } else if (a == "-h" || a == "--help") {
      std::printf("lpm %s: Lattice Particle Method dynamic fracture simulator\n\n%s%s",
                  LPM_VERSION, kUsage, kHelp);
      c.exit = 0;
    } else if (a == "--version") {
      std::printf("lpm %s (%s)\n", LPM_VERSION, LUA_RELEASE);
      c.exit = 0;
    } else if (a == "-q" || a == "--quiet") {
      c.quiet = true;
    } else if (a == "--profile") {
      c.profile = true;
    } else if (a == "--allow-unused") {
      c.allow_unused = true;
    } else if (a == "--threads") {
      c.exit = i + 1 < argc ? parse_threads(argv[++i], &c.threads) : usage_error("--threads needs a number");
    } else if (a == "--jobs") {
      c.exit =
          i + 1 < argc ? parse_threads(argv[++i], &c.jobs) : usage_error("--jobs needs a number");
    } else if (a.rfind("--threads=", 0) == 0) {
      c.exit = parse_threads(a.substr(10), &c.threads);
    } else {
      c.exit = usage_error("unknown option '" + a + "'" + option_hint(a));
    }
  }
  if (c.exit >= 0) return c;
  if (positional.empty()) {
    c.exit = usage_error("no command given");
    return c;
  }
  c.command = positional[0];
  std::size_t next = 1;
  if (c.command == "run" || c.command == "ensemble") {
    if (positional.size() < 2) {
      c.exit = usage_error(c.command + " needs a case script");
      return c;
    }
    c.script = positional[next++];
  } else if (c.command == "console") {
    if (positional.size() >= 2 && !lpm::scripting::parse_parameter(positional[1], nullptr))
      c.script = positional[next++];
  } else if (c.command.size() > 4 && c.command.compare(c.command.size() - 4, 4, ".lua") == 0) {
    c.script = c.command;
    c.command = "run";
  } else {
    c.exit = usage_error("unknown command '" + c.command + "'");
    return c;
  }
  c.parameters.assign(positional.begin() + static_cast<long>(next), positional.end());
  if (c.jobs > 0 && c.command != "ensemble") c.exit = usage_error("--jobs is ensemble's option");
  return c;
}

// lpm ensemble: seeds= and dir= are its own; every other parameter goes to each run.
int ensemble(const CommandLine& c) {
  lpm::scripting::EnsembleOptions o;
  o.script = c.script;
  o.jobs = std::max(1, c.jobs);
  o.threads = c.threads;
  std::string seeds;
  for (const std::string& text : c.parameters) {
    std::pair<std::string, std::string> p;
    if (!lpm::scripting::parse_parameter(text, &p))
      return usage_error("parameters read name=value, got '" + text + "'");
    if (p.first == "seeds")
      seeds = p.second;
    else if (p.first == "dir")
      o.directory = p.second;
    else if (p.first == "seed" || p.first == "out" || p.first == "restart")
      return usage_error("ensemble sets " + p.first + "= for each run itself");
    else
      o.parameters.push_back(text);
  }
  if (seeds.empty()) return usage_error("ensemble needs seeds=, e.g. seeds=1-16");
  try {
    o.seeds = lpm::scripting::parse_seeds(seeds);
    return lpm::scripting::run_ensemble(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lpm: %s\n", e.what());
    return seeds.empty() ? 2 : 1;
  }
}

// name=value parameters into the interpreter's options; restart=FILE is lpm's own.
int read_parameters(const CommandLine& c, InterpreterOptions& options) {
  for (const std::string& text : c.parameters) {
    std::pair<std::string, std::string> p;
    if (!lpm::scripting::parse_parameter(text, &p))
      return usage_error("parameters read name=value, got '" + text + "'");
    if (p.first == "restart") {  // not the script's: the checkpoint to continue from
      if (p.second.empty()) return usage_error("restart= needs a checkpoint file");
      if (!options.restart.empty()) return usage_error("restart= given twice");
      options.restart = p.second;
      continue;
    }
    options.params.push_back(p);
  }
  return -1;
}

// Under mpirun only rank 0 prints; the others keep their stderr for an error of their own.
FILE* error_stream = stderr;

void quiet_other_processes() {
  using lpm::scripting::is_root;
  if (is_root()) return;
  const int fd = dup(STDERR_FILENO);
  if (fd >= 0) error_stream = fdopen(fd, "w");
  if (!error_stream) error_stream = stderr;
  if (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr)) return;
}

int run_case(Interpreter& interpreter, const CommandLine& c) {
  std::string error;
  if (!interpreter.run_file(c.script, &error) || !lpm::scripting::end_collectives(&error)) {
    // The script stopped early: parameters it had not reached yet are not "unused".
    lpm::scripting::fail_processes(error, error_stream);
    return 1;
  }
  if (!restart_used(interpreter)) return 1;
  return report_unused(interpreter, c.script, c.allow_unused, false) ? 1 : 0;
}

int console(Interpreter& interpreter, const CommandLine& c) {
  bool script_ok = true;
  if (!c.script.empty()) {
    std::string error;
    script_ok = interpreter.run_file(c.script, &error, true);
    if (!script_ok) std::fprintf(stderr, "%s\n", error.c_str());
    const auto& names = interpreter.exported_locals();
    if (!names.empty() && isatty(STDIN_FILENO)) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      std::printf("locals of %s, now globals: %s\n", c.script.c_str(), list.c_str());
    }
    if (script_ok) report_unused(interpreter, c.script, c.allow_unused, true);
  }
  ConsoleOptions options;
  options.interactive = isatty(STDIN_FILENO) != 0;
  if (options.interactive) options.history_file = history_path();
  const int failures = lpm::scripting::run_console(interpreter, options);
  if (options.interactive) return 0;
  return script_ok && failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  process_defaults(argv);
  const CommandLine c = parse_command_line(argc, argv);
  if (c.exit >= 0) return c.exit;
  if (c.command == "ensemble") return ensemble(c);
  InterpreterOptions options;
  options.quiet = c.quiet;
  options.profile = c.profile;
  options.progress = isatty(STDERR_FILENO) != 0;
  options.console = c.command == "console";
  if (const int status = read_parameters(c, options); status >= 0) return status;
  int processes = 1;
  try {
    processes = lpm::scripting::init_processes(&argc, &argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lpm: %s\n", e.what());
    return 1;
  }
  struct Finalize {
    ~Finalize() { lpm::scripting::finalize_processes(); }
  } finalize;
  if (processes > 1 && c.command == "console") {
    if (lpm::scripting::is_root())
      std::fprintf(stderr, "lpm: the console runs on one process; use lpm run under mpirun\n");
    return 2;
  }
  quiet_other_processes();
  if (!lpm::scripting::is_root()) options.progress = false;
  // Run files of distributed simulations close together after the script (run_output.hpp).
  struct CloseOutputs {
    ~CloseOutputs() { lpm::scripting::close_retired_outputs(); }
  } close_outputs;
  try {
    if (c.threads > 0) {
      lpm::set_threads(c.threads);
    } else if (processes > 1 && !lpm::threads_chosen()) {
      // Under mpirun the processes on a machine share its cores: each takes its share
      // (Open MPI names the processes on this node), not every core.
      const char* local = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE");
      const int here = local ? std::max(1, std::atoi(local)) : processes;
      lpm::set_default_threads(
          std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / here));
    }
    Interpreter interpreter(std::move(options));
    return c.command == "run" ? run_case(interpreter, c) : console(interpreter, c);
  } catch (const std::exception& e) {
    lpm::scripting::fail_processes(std::string("lpm: ") + e.what(), error_stream);
    return 1;
  }
}

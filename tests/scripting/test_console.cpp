// The interactive console on a terminal (a pseudo-terminal here, as a user's xterm): Ctrl-C
// drops the line being typed, also a ">>" continuation, instead of killing the console;
// the history is written entry by entry; Tab completes properties; exit leaves with status 0.
#include <doctest/doctest.h>

#include <poll.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "support.hpp"

using namespace lpm::test;

namespace {

// Reads from the terminal until `what` has appeared (after `from`), or 10 s have passed.
bool wait_for(int fd, std::string& screen, const std::string& what, std::size_t from = 0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (screen.find(what, from) == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    char buf[512];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) return false;
    screen.append(buf, static_cast<std::size_t>(n));
  }
  return true;
}

void type(int fd, const std::string& keys) { REQUIRE(::write(fd, keys.data(), keys.size()) == static_cast<ssize_t>(keys.size())); }

}  // namespace

TEST_CASE("console on a terminal: Ctrl-C drops the line, history is kept as you go, exit leaves") {
  TempDir home;
  int fd = -1;
  const pid_t pid = ::forkpty(&fd, nullptr, nullptr, nullptr);
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::setenv("HOME", home.path().c_str(), 1);
    ::execl(LPM_BINARY, "lpm", "console", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::string screen;
  REQUIRE(wait_for(fd, screen, "> "));
  type(fd, "x = 1 +\r");
  REQUIRE(wait_for(fd, screen, ">> "));
  std::size_t mark = screen.size();
  type(fd, "\x03");  // Ctrl-C in the continuation: the statement is dropped
  REQUIRE(wait_for(fd, screen, "^C", mark));
  REQUIRE(wait_for(fd, screen, "> ", screen.find("^C", mark)));
  mark = screen.size();
  type(fd, "half typed");
  type(fd, "\x03");  // Ctrl-C on a half-typed line
  REQUIRE(wait_for(fd, screen, "^C", mark));
  mark = screen.size();
  type(fd, "print(40 + 2, x)\r");  // the console is alive, and x was never assigned
  CHECK(wait_for(fd, screen, "42\tnil", mark));
  // The history file has the entry before the console ends.
  const std::string history = read_file(home / ".lpm_history");
  CHECK(history.find("print(40 + 2, x)") != std::string::npos);
  CHECK(history.find("half typed") == std::string::npos);
  // Tab completes a handle's properties after '.' (and its methods after ':').
  type(fd, "s = lpm.simulation{body = lpm.body{lattice = 'square', spacing = 1e-3, box = {0, 0, 0.004, 0.004},"
           " material = lpm.material{E = 1e9, nu = 0.2, rho = 1000}}}\r");
  mark = screen.size();
  type(fd, "s.dt_l\t");
  CHECK(wait_for(fd, screen, "s.dt_limit", mark));
  type(fd, " > 0\r");
  CHECK(wait_for(fd, screen, "true", mark));
  type(fd, "exit\r");
  int status = -1;
  ::waitpid(pid, &status, 0);
  ::close(fd);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
}

// Ctrl-C during set-up: the engine's long set-up loops (here the band cell's calibration of
// the energy-consistent regularisation) poll the interrupt request that the scripting
// layer's SIGINT handler sets, so that lpm stops at once with a message naming the loop and
// the script line, as it stops a run, instead of finishing the set-up first.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "support.hpp"

using namespace lpm::test;

TEST_CASE("SIGINT during a simulation's set-up stops lpm promptly, naming what it interrupted") {
  TempDir dir;
  // l_ch / Dp = 1000 with nu = -0.8, the corner of the supported range: its calibration
  // takes seconds (7.8 s on a loaded 2-core machine, docs/theory.md §5).
  const std::string script = dir / "slow.lua";
  write_file(script, R"lua(
local m = lpm.material{E = 32e9, nu = -0.8, rho = 2450, strength = math.sqrt(2 * 3 * 32e9 / 1.0), Gf = 3}
local b = lpm.body{spacing = 1e-3, box = {0, 0, 0.004, 0.004}, material = m}
io.stdout:write("setting up\n")
io.stdout:flush()
local sim = lpm.simulation{body = b}
print("set up")
)lua");
  const std::string out = dir / "out", err = dir / "err";
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(126);
    ::execl(LPM_BINARY, "lpm", "run", script.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  auto elapsed = [](auto since) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
  };
  const auto started = std::chrono::steady_clock::now();
  while (read_file(out).find("setting up") == std::string::npos && elapsed(started) < 20)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(read_file(out).find("setting up") != std::string::npos);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // inside the calibration
  REQUIRE(::kill(pid, SIGINT) == 0);
  const auto signalled = std::chrono::steady_clock::now();
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0 && elapsed(signalled) < 5)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const double took = elapsed(signalled);
  if (took >= 5) {  // still setting up: the signal was not seen
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
  }
  INFO("stderr: " << read_file(err));
  CHECK(took < 5);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 1);
  CHECK(read_file(err).find("slow.lua:6: interrupted during the band cell's") != std::string::npos);
  CHECK(read_file(out).find("set up") == std::string::npos);
}

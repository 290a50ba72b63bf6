// Another lpm run, for the tests of the output lock (file_lock.hpp, output_paths.hpp): a
// child process that takes what `hold` returns (a FileLock, a run file, claims), reports
// through a pipe, and keeps it until it is killed, kill -9 as a crash would.
#pragma once
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

namespace lpm::test {

template <class Hold>
pid_t hold_in_child(Hold hold) {
  int ready[2];
  REQUIRE(::pipe(ready) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(ready[0]);
    char ok = 'n';
    try {
      auto held = hold();
      ok = 'y';
      (void)!::write(ready[1], &ok, 1);
      for (;;) ::pause();
    } catch (...) {
      (void)!::write(ready[1], &ok, 1);
    }
    ::_exit(1);
  }
  ::close(ready[1]);
  char ok = 0;
  REQUIRE(::read(ready[0], &ok, 1) == 1);
  ::close(ready[0]);
  REQUIRE(ok == 'y');
  return pid;
}

// kill -9, and the child reaped.
inline void kill_child(pid_t pid) {
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
}

}  // namespace lpm::test

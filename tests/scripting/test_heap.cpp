// The heap warm-up before a large body (scripting/heap.hpp, docs/memory.md): when it runs and
// when it leaves the heap alone. Whether it speeds the set-up is measured, not tested
// (tools/bench_memory.sh).
#include <doctest/doctest.h>
#include <malloc.h>

#include <cstdlib>
#include <optional>
#include <string>

#include "engine/core/parallel.hpp"
#include "scripting/heap.hpp"

using namespace lpm::scripting;

namespace {
// Sets an environment variable for a scope, restoring it afterwards.
struct ScopedEnv {
  std::string name;
  std::optional<std::string> saved;
  ScopedEnv(const char* n, const char* value) : name(n) {
    if (const char* v = std::getenv(n)) saved = v;
    if (value)
      setenv(n, value, 1);
    else
      unsetenv(n);
  }
  ~ScopedEnv() {
    if (saved)
      setenv(name.c_str(), saved->c_str(), 1);
    else
      unsetenv(name.c_str());
  }
};
constexpr const char* kOurs =
    "glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1099511627776";
constexpr std::size_t kMiB = std::size_t(1) << 20;
}  // namespace

TEST_CASE(
    "warm_heap: only where the heap keeps what it frees, on two threads, for 64 MiB or more") {
  const int before = lpm::threads();
  lpm::set_threads(2);
  {
    ScopedEnv tunables("GLIBC_TUNABLES", kOurs), off("LPM_WARM_HEAP", nullptr);
    // This test process's heap holds far less than 256 MiB free, so the warming runs: it
    // touches what the free blocks lack. (Its own glibc was not started with those tunables,
    // so the block goes back to the kernel when freed; lpm's is kept.)
    const std::size_t free_now = mallinfo2().fordblks;
    REQUIRE(free_now < 128 * kMiB);
    const std::size_t warmed = warm_heap(256 * kMiB);
    CHECK(warmed > 128 * kMiB);
    CHECK(warmed <= 256 * kMiB);
    CHECK(warm_heap(32 * kMiB) == 0);  // not worth it
    {
      ScopedEnv no("LPM_WARM_HEAP", "0");
      CHECK(warm_heap(256 * kMiB) == 0);
    }
  }
  for (const char* t :
       {static_cast<const char*>(nullptr), "glibc.malloc.hugetlb=0",
        "glibc.malloc.mmap_max=0",  // freed memory trimmed from the top
        "glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1048576",  // below the size
        "glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1099511627776:glibc.malloc.mmap_max=4",
        "xglibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1099511627776"}) {
    CAPTURE(t ? t : "(unset)");
    ScopedEnv tunables("GLIBC_TUNABLES", t);
    CHECK(warm_heap(256 * kMiB) == 0);
  }
  lpm::set_threads(1);
  {
    ScopedEnv tunables("GLIBC_TUNABLES", kOurs);
    CHECK(warm_heap(256 * kMiB) == 0);  // one thread faults no faster ahead of time
  }
  lpm::set_threads(before);
}

#include "scripting/heap.hpp"

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <string>

#include "engine/core/parallel.hpp"

namespace lpm::scripting {

namespace {
// A glibc.malloc tunable's value from GLIBC_TUNABLES, or -1 when it is not set.
long long tunable(const std::string& tunables, const std::string& name) {
  const std::string key = "glibc.malloc." + name + "=";
  std::size_t at = 0;
  long long value = -1;
  while ((at = tunables.find(key, at)) != std::string::npos) {  // the last setting counts
    if (at == 0 || tunables[at - 1] == ':')
      value = std::strtoll(tunables.c_str() + at + key.size(), nullptr, 10);
    at += key.size();
  }
  return value;
}

// Freed blocks of `bytes` stay in the heap: no separate mappings (given back on free) and
// no trimming of the heap's top below that size.
bool heap_keeps(std::size_t bytes) {
  const char* env = std::getenv("GLIBC_TUNABLES");
  if (!env) return false;
  const std::string t = env;
  return tunable(t, "mmap_max") == 0 &&
         tunable(t, "trim_threshold") >= static_cast<long long>(bytes);
}
}  // namespace

std::size_t set_up_bytes(double particles, int bonds_per_particle) {
  // Peak resident memory of whole set-ups (t_end = 1e-9, /usr/bin/time): the 3D compact
  // tension at Dp = 1 mm, 1.38 GB for 10^6 grid cells with 9 bonds each, and the
  // Kalthoff-Winkler plate at 0.125 mm, 1.07 GB for 1.28 M cells with 4: about 390 bytes
  // per particle and 106 per bond (2% under both).
  const double bytes = particles * (390.0 + 106.0 * bonds_per_particle);
  return bytes > 0 ? static_cast<std::size_t>(bytes) : 0;
}

std::size_t warm_heap(std::size_t bytes) {
  constexpr std::size_t kWorthIt = std::size_t(64) << 20;  // below, faults cost milliseconds
  if (available_threads() < 2 || bytes < kWorthIt || !heap_keeps(bytes)) return 0;
  if (const char* off = std::getenv("LPM_WARM_HEAP"); off && std::string(off) == "0") return 0;
  const long pages = sysconf(_SC_AVPHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) bytes = std::min(bytes, static_cast<std::size_t>(pages) * page / 2);
  const std::size_t free_now = mallinfo2().fordblks;  // already faulted in
  if (bytes <= free_now) return 0;
  bytes -= free_now;
  auto* block = static_cast<volatile char*>(std::malloc(bytes));
  if (!block) return 0;
  constexpr Index kStride = 4096;  // one write per small page faults it (or its huge page) in
  for_chunks(static_cast<Index>(bytes / kStride), [&](Index i, Index n) {
    for (Index p = i; p < i + n; ++p) block[p * kStride] = 0;
  });
  std::free(const_cast<char*>(block));
  return bytes;
}

}  // namespace lpm::scripting

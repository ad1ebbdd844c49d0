#include "pipeline/detail/process.h"

#include <malloc.h>
#include <oneapi/tbb/version.h>
#include <sys/resource.h>

#include <cstddef>
#include <cstdio>

#include "compute/embree_scene.h"
#include "store/bank.h"

namespace skinbank::pipeline {

ThreadLimit::ThreadLimit(int threads) {
  if (threads > 0)
    control_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                     static_cast<std::size_t>(threads));
}
ThreadLimit::~ThreadLimit() = default;

void trim_heap() {
#ifdef __GLIBC__
  ::malloc_trim(0);
#endif
}

void map_large_blocks() {
#ifdef __GLIBC__
  ::mallopt(M_MMAP_THRESHOLD, 1 << 20);
  ::mallopt(M_TRIM_THRESHOLD, 4 << 20);
#endif
}

void use_one_malloc_arena() {
#ifdef __GLIBC__
  ::mallopt(M_ARENA_MAX, 1);
#endif
}

std::string library_versions() {
  return "HDF5 " + store::hdf5_version() + ", oneTBB " + TBB_runtime_version() + ", Embree " +
         embree_version();
}

std::string resource_usage() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  const double cpu =
      double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  double anon_mib = 0, file_mib = 0;
  if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
    char line[256];
    while (std::fgets(line, sizeof line, f)) {
      long kib = 0;
      if (std::sscanf(line, "RssAnon: %ld", &kib) == 1) anon_mib = double(kib) / 1024.0;
      if (std::sscanf(line, "RssFile: %ld", &kib) == 1) file_mib = double(kib) / 1024.0;
    }
    std::fclose(f);
  }
  const struct mallinfo2 m = ::mallinfo2();
  const double malloc_mib = double(m.uordblks + m.hblkhd) / (1024.0 * 1024.0);
  char text[160];
  std::snprintf(text, sizeof text,
                "CPU %8.3f s, RSS %5.1f + %4.1f MiB (anonymous + files), malloc %5.1f, peak %5.1f", cpu,
                anon_mib, file_mib, malloc_mib, double(u.ru_maxrss) / 1024.0);
  return text;
}

}  // namespace skinbank::pipeline

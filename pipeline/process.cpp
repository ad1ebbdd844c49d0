#include "pipeline/process.h"

#include <malloc.h>
#include <oneapi/tbb/version.h>

#include <cstddef>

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

}  // namespace skinbank::pipeline

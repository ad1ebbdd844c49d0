#pragma once
// Process-wide settings an operation's caller chooses: worker threads and the heap policy.
#include <memory>
#include <string>

#include <tbb/global_control.h>

namespace skinbank::pipeline {

//! Limits TBB to `threads` worker threads for its lifetime (0 = all cores).
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  std::unique_ptr<tbb::global_control> control_;
};

//! Gives the pages of freed heap memory back to the system (glibc's malloc_trim). Called between the
//! stages of an operation: a stage's large buffers freed by several threads otherwise stay resident
//! between the allocations still live in the heap, and add to the next stage's peak.
void trim_heap();

//! Process-wide malloc setting for `add`, whose peak is mostly fixed-size structures: blocks of
//! 1 MiB and more (the domain's per-triangle tables, the clustering's cells, tables and word cache)
//! are mapped on their own and given back to the kernel when freed. glibc's default mapping threshold
//! rises to the largest block freed so far, after which such blocks come from the heap and the pages
//! of freed ones stay resident. The heap's top is given back beyond 4 MiB: a smaller fixed trim
//! threshold makes a large `add` fault in many more pages. Not for `reconstitute`, whose chunks are
//! freed and allocated again once per chunk: mapping them costs it a page fault per page of every chunk.
void map_large_blocks();

//! One malloc arena for all threads: the pipelines' chunks are allocated on one thread and freed on
//! another, and per-thread arenas each keep their own free pages. Call before any thread starts.
void use_one_malloc_arena();

//! The process's CPU time and memory now, for a timing log: "CPU 1.234 s, RSS 120.5 + 30.1 MiB
//! (anonymous + files), malloc 100.2, peak 150.3" (resident pages split into anonymous ones, the heap
//! and stacks, and file-backed ones, the libraries; what malloc has handed out and not got back).
std::string resource_usage();

//! The libraries the operations run on and their versions, e.g. "HDF5 1.10.8, oneTBB 2021.8,
//! Embree 3.13.5".
std::string library_versions();

}  // namespace skinbank::pipeline

#pragma once
// Shared plumbing of the subcommands: thread count, progress line, error reporting.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <tbb/global_control.h>

namespace skinbank::cli {

//! Adds --threads N to a subcommand (0 or absent = all cores).
void add_threads_option(CLI::App& cmd, int& threads);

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
//! stages of a command: a stage's large buffers freed by several threads otherwise stay resident
//! between the allocations still live in the heap, and add to the next stage's peak.
void trim_heap();

//! Process-wide malloc setting for `add`, whose peak is mostly fixed-size structures: blocks of
//! 1 MiB and more (the domain's per-triangle tables, the clustering's cells, tables and word cache)
//! are mapped on their own and given back to the kernel when freed. glibc's default mapping threshold
//! rises to the largest block freed so far, after which such blocks come from the heap and the pages
//! of freed ones stay resident (igea `add` peaked 1.5 to 2 MiB higher). The heap's top is given back
//! beyond 4 MiB: the fixed 128 KiB that comes with a fixed threshold made a 17M-triangle `add` fault
//! in 2.5 times as many pages. Not for `reconstitute`, whose chunks are freed and allocated again
//! once per chunk: mapping them costs it a page fault per page of every chunk.
void map_large_blocks();

//! A one-line progress display on stderr, redrawn at most 10 times a second, and only when stderr
//! is a terminal (quiet otherwise). Thread-safe.
class Progress {
 public:
  Progress(std::string label, std::uint64_t total);
  ~Progress();  //!< clears the line
  void advance(std::uint64_t n);
  void set_label(std::string label);

 private:
  void draw(bool force);
  std::mutex mutex_;
  std::string label_;
  std::uint64_t total_, done_ = 0;
  bool tty_;
  std::chrono::steady_clock::time_point last_{};
};

//! Runs body and turns exceptions into one message "skinbank <cmd>: <what>" on stderr (escaped and
//! cut to one line, stream/message_text.h) and exit code 1.
int run_command(const std::string& name, const std::function<void()>& body);

//! Parses argv with app and runs the chosen subcommand: its exit code (0, or the code of the error a
//! command already reported). A usage error (unknown option, missing argument, an option that does
//! not apply) is one line "skinbank <cmd>: <problem>" and exit code 2; an input file refused by
//! input_file() is one line and exit code 1; --help and --version print and exit 0.
int parse_and_run(CLI::App& app, int argc, char** argv);

//! "skinbank: warning: <message>" on stderr (not for errors: those are thrown).
void warn(const std::string& message);

//! The check of an option naming a file the command reads: it must exist and be a regular file
//! (stream::require_regular_file). A failure is bad input (exit 1), not a usage error.
CLI::Validator input_file();

//! Informational output for the user (stdout), e.g. a summary line. Clears a progress line drawn on
//! the terminal first, so the two never share a line.
void say(const std::string& line);

//! v with `precision` significant digits (iostream's default notation), for report lines.
std::string format_number(double v, int precision = 4);

}  // namespace skinbank::cli

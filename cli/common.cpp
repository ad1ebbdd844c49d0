#include "cli/common.h"

#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string_view>
#include <thread>

#include "compute/core/errors.h"
#include "stream/message_text.h"
#include "stream/output_guard.h"

namespace skinbank::cli {

namespace {
// Whether some Progress has drawn on the terminal and not cleared its line since.
std::atomic<bool> g_progress_drawn{false};

// SKINBANK_TIMINGS=1: every stage label is logged to stderr with the seconds since the process's
// first Progress, one line each (for profiling; independent of the terminal line).
bool timings_enabled() {
  static const bool on = [] {
    const char* v = std::getenv("SKINBANK_TIMINGS");
    return v && *v && std::string_view(v) != "0";
  }();
  return on;
}
void log_timing(const std::string& label) {
  static const auto origin = std::chrono::steady_clock::now();
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - origin).count();
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  const double cpu =
      double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  // Resident memory now, split into anonymous (heap, stacks) and file-backed (libraries) pages.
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
  const struct mallinfo2 m = ::mallinfo2();  // bytes malloc has handed out and not got back
  const double malloc_mib = double(m.uordblks + m.hblkhd) / (1024.0 * 1024.0);
  std::fprintf(
      stderr,
      "[%8.3f s, CPU %8.3f s, RSS %5.1f + %4.1f MiB (anonymous + files), malloc %5.1f, peak %5.1f] %s\n", t,
      cpu, anon_mib, file_mib, malloc_mib, double(u.ru_maxrss) / 1024.0, label.c_str());
}
}  // namespace

Progress::Progress(std::string label, std::uint64_t total)
    : label_(std::move(label)), total_(total), tty_(::isatty(STDERR_FILENO) == 1) {
  if (timings_enabled()) log_timing(label_);
}

Progress::~Progress() {
  if (tty_) {
    std::fprintf(stderr, "\r\033[K");
    g_progress_drawn = false;
  }
  if (timings_enabled()) log_timing("done: " + label_);
}

void Progress::advance(std::uint64_t n) {
  std::lock_guard lock(mutex_);
  done_ += n;
  draw(false);
}

void Progress::set_label(const std::string& label, std::uint64_t total) {
  std::lock_guard lock(mutex_);
  label_ = label;
  total_ = total;
  done_ = 0;
  if (timings_enabled()) {
    if (tty_) std::fprintf(stderr, "\r\033[K");
    log_timing(label_);
  }
  draw(true);
}

void Progress::warn(const std::string& message) {
  std::lock_guard lock(mutex_);
  if (tty_) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "warning: %s\n", message.c_str());
  draw(true);
}

void Progress::draw(bool force) {
  if (!tty_) return;
  auto now = std::chrono::steady_clock::now();
  if (!force && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  if (total_ > 0)
    std::fprintf(stderr, "\r\033[K%s %5.1f%% (%llu/%llu)", label_.c_str(),
                 100.0 * double(done_) / double(total_), static_cast<unsigned long long>(done_),
                 static_cast<unsigned long long>(total_));
  else
    std::fprintf(stderr, "\r\033[K%s ...", label_.c_str());
  std::fflush(stderr);
  g_progress_drawn = true;
}

namespace {

//! The subcommand argv names (the first argument that is one), for messages of errors raised while
//! parsing.
std::string command_name(const CLI::App& app, int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
      if (sub->check_name(argv[i])) return sub->get_name();
  return "";
}

void report(const std::string& command, const std::string& problem) {
  std::cerr << "skinbank" << (command.empty() ? "" : " " + command) << ": "
            << stream::printable_message(problem) << "\n";
}

}  // namespace

int parse_and_run(CLI::App& app, int argc, char** argv, bool speak) {
  const auto say_usage = [&](const std::string& problem) {
    if (speak) report(command_name(app, argc, argv), problem);
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // the command already said what went wrong
  } catch (const CLI::CallForHelp& e) {
    return speak ? app.exit(e) : e.get_exit_code();
  } catch (const CLI::CallForAllHelp& e) {
    return speak ? app.exit(e) : e.get_exit_code();
  } catch (const CLI::CallForVersion& e) {
    return speak ? app.exit(e) : e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    say_usage(std::string(e.what()) + " (see --help)");
    return 2;
  } catch (const std::bad_alloc&) {
    say_usage("out of memory");
    return 1;
  } catch (const std::exception& e) {  // an input refused by input_file(), before the command ran
    say_usage(e.what());
    return 1;
  }
  return 0;
}

CLI::Validator input_file() {
  return CLI::Validator(
      [](std::string& path) {
        stream::require_regular_file(path);
        return std::string();
      },
      "FILE");
}

int run_command(const std::string& name, const std::function<void()>& body) {
  try {
    body();
    return 0;
  } catch (const std::bad_alloc&) {
    report(name, "out of memory");
  } catch (const std::exception& e) {
    report(name, e.what());
  }
  return 1;
}

void say(const std::string& line) {
  if (g_progress_drawn.exchange(false)) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
  }
  std::cout << line << std::endl;
}

void say_error(const std::string& line) {
  if (g_progress_drawn.exchange(false)) std::fprintf(stderr, "\r\033[K");
  std::cerr << stream::printable_message(line) << std::endl;
}

void warn(const std::string& message) { std::cerr << "skinbank: warning: " << message << std::endl; }

std::string format_number(double v, int precision) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

}  // namespace skinbank::cli

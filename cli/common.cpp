#include "cli/common.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>
#include <string_view>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "pipeline/detail/process.h"
#include "pipeline/option_table.h"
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
bool progress_forced() {
  const char* v = std::getenv("SKINBANK_PROGRESS");
  return v && std::string_view(v) == "1";
}
void log_timing(const std::string& label) {
  static const auto origin = std::chrono::steady_clock::now();
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - origin).count();
  std::fprintf(stderr, "[%8.3f s, %s] %s\n", t, pipeline::resource_usage().c_str(), label.c_str());
}
}  // namespace

Progress::Progress(std::string label, std::uint64_t total, std::string failures)
    : label_(std::move(label)),
      failures_(std::move(failures)),
      total_(total),
      tty_(::isatty(STDERR_FILENO) == 1 || progress_forced()) {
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
  done_ = drawn_ = 0;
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

void Progress::failed(const std::string& problem) {
  std::lock_guard lock(mutex_);
  say_error(failures_ + problem);
  draw(true);
}

void Progress::draw(bool force) {
  if (!tty_) return;
  auto now = std::chrono::steady_clock::now();
  const bool moved = total_ > 0 && (done_ >= total_ ? drawn_ < total_ : 20 * (done_ - drawn_) >= total_);
  if (!force && !moved && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  drawn_ = done_;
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

// What the chosen subcommand's errors are told in: its long flag names (the library's option names
// are shown as these) and whether it was asked for --json.
std::set<std::string> g_flags;
bool g_json = false;

//! The subcommand argv names (the first argument that is one), for messages of errors raised while
//! parsing.
std::string command_name(const CLI::App& app, int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
      if (sub->check_name(argv[i])) return sub->get_name();
  return "";
}

std::vector<std::string> long_names(const CLI::App& cmd) {
  std::vector<std::string> names;
  for (const CLI::Option* opt : cmd.get_options())
    for (const std::string& n : opt->get_lnames()) names.push_back(n);
  return names;
}

//! The command line's spelling of a library option name ("max_offset" -> "--max-offset"); "" when
//! the command has no such flag.
std::string flag_of(const std::string& option) {
  for (const char* prefix : {"", "no-"})
    if (g_flags.count(std::string(prefix) + pipeline::dashed(option)))
      return "--" + std::string(prefix) + pipeline::dashed(option);
  return "";
}

}  // namespace

//! The library names an option in a message as `name`; the command line shows its flag instead.
std::string respell(const std::string& message) {
  std::string out;
  std::size_t at = 0;
  while (true) {
    const std::size_t open = message.find('`', at);
    const std::size_t close = open == std::string::npos ? open : message.find('`', open + 1);
    if (close == std::string::npos) break;
    const std::string flag = flag_of(message.substr(open + 1, close - open - 1));
    out += message.substr(at, open - at) + (flag.empty() ? message.substr(open, close + 1 - open) : flag);
    at = close + 1;
  }
  return out + message.substr(at);
}

namespace {

void report(const std::string& command, const std::string& problem, const std::string& file = "",
            const std::string& option = "") {
  const std::string text = respell(problem);
  std::cerr << "skinbank" << (command.empty() ? "" : " " + command) << ": " << stream::printable_message(text)
            << "\n";
  if (!g_json) return;
  const auto or_null = [](const std::string& s) { return s.empty() ? nlohmann::json() : nlohmann::json(s); };
  say_json(nlohmann::json{
      {"error", text}, {"command", or_null(command)}, {"file", or_null(file)}, {"option", or_null(option)}});
}

//! A usage error in words, with the nearest command or flag when one was mistyped.
std::string usage_problem(const CLI::App& app, const CLI::ParseError& e, const std::string& command, int argc,
                          char** argv, std::string& option) {
  std::vector<std::string> commands;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    commands.push_back(sub->get_name());
  if (command.empty()) {
    for (int i = 1; i < argc; ++i) {
      if (argv[i][0] == '-') continue;
      const std::string near = pipeline::nearest_name(argv[i], commands);
      return "unknown command '" + std::string(argv[i]) + "'" +
             (near.empty() ? "" : " (did you mean `" + near + "`?)");
    }
    return e.what();
  }
  const CLI::App* sub = app.get_subcommand(command);
  const std::vector<std::string> names = long_names(*sub);
  bool after = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (!after) {
      after = sub->check_name(arg);
      continue;
    }
    if (arg == "--") break;
    if (arg.rfind("--", 0) != 0) continue;
    const std::string name = arg.substr(2, arg.find('=') - 2);
    if (std::find(names.begin(), names.end(), name) != names.end() || name == "help") continue;
    const std::string near = pipeline::nearest_name(name, names);
    option = "--" + name;
    return "unknown option --" + name + (near.empty() ? "" : " (did you mean --" + near + "?)");
  }
  const std::string what = e.what();
  if (what.rfind("--", 0) == 0) option = what.substr(0, what.find_first_of(": "));
  return what;
}

}  // namespace

int parse_and_run(CLI::App& app, int argc, char** argv, bool speak) {
  const std::string command = command_name(app, argc, argv);
  if (!command.empty()) {
    for (const std::string& n : long_names(*app.get_subcommand(command))) g_flags.insert(n);
    for (int i = 1; i < argc; ++i) g_json = g_json || std::string_view(argv[i]) == "--json";
  }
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
    std::string option;
    const std::string problem = usage_problem(app, e, command, argc, argv, option);
    if (speak) report(command, problem + " (see --help)", "", option);
    return 2;
  } catch (const std::bad_alloc&) {
    if (speak) report(command, "out of memory");
    return 1;
  } catch (const FormatError& e) {  // an input refused by input_file(), before the command ran
    if (speak) report(command, e.what(), e.file());
    return 1;
  } catch (const std::exception& e) {
    if (speak) report(command, e.what());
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
  } catch (const pipeline::OptionError& e) {  // a usage error the library found
    const std::string flag = flag_of(e.option());
    report(name, flag.empty() ? e.what() : flag + ": " + e.problem(), "", flag.empty() ? e.option() : flag);
    return 2;
  } catch (const std::bad_alloc&) {
    report(name, "out of memory");
  } catch (const FormatError& e) {
    report(name, e.what(), e.file());
  } catch (const std::exception& e) {
    report(name, e.what());
  }
  return 1;
}

void on_run(CLI::App& cmd, const std::string& name, std::function<void()> body) {
  cmd.callback([name, body = std::move(body)] {
    const int rc = run_command(name, body);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

void say_json(const nlohmann::json& j) {
  say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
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

std::string version_text(const std::string& program) {
  return program + " " + SKINBANK_VERSION + "\nlibraries: " + pipeline::library_versions() + ", CLI11 " +
         CLI11_VERSION + ", nlohmann_json " + std::to_string(NLOHMANN_JSON_VERSION_MAJOR) + "." +
         std::to_string(NLOHMANN_JSON_VERSION_MINOR) + "." + std::to_string(NLOHMANN_JSON_VERSION_PATCH);
}

void warn(const std::string& message) { std::cerr << "skinbank: warning: " << message << std::endl; }

}  // namespace skinbank::cli

#pragma once
// Shared plumbing of the subcommands: progress line, error reporting, report lines.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "pipeline/detail/process.h"
#include "pipeline/progress.h"
#include "pipeline/summary.h"

namespace skinbank::cli {

using pipeline::ThreadLimit;

//! A one-line progress display on stderr when it is a terminal (or SKINBANK_PROGRESS=1 asks for it),
//! quiet otherwise. Redrawn 10 times a second, and whenever the count has moved by a twentieth of the
//! total or reached it, so that a stage shorter than a tenth of a second still shows its percentages
//! move. Thread-safe. Warnings go to stderr as "warning: <message>", a failed part of a batch to stderr
//! as one line `failures` (e.g. "skinbank: build: ") then the problem.
class Progress final : public pipeline::Progress {
 public:
  Progress(std::string label, std::uint64_t total, std::string failures = "skinbank: ");
  ~Progress() override;  //!< clears the line
  void advance(std::uint64_t n) override;
  void set_label(const std::string& label, std::uint64_t total = 0) override;
  void warn(const std::string& message) override;
  void failed(const std::string& problem) override;

 private:
  void draw(bool force);
  std::mutex mutex_;
  std::string label_;
  std::string failures_;
  std::uint64_t total_, done_ = 0;
  std::uint64_t drawn_ = 0;  // the count last drawn
  bool tty_;
  std::chrono::steady_clock::time_point last_{};
};

//! Runs body and turns exceptions into one message "skinbank <cmd>: <what>" on stderr (escaped and
//! cut to one line, stream/message_text.h) and exit code 1.
int run_command(const std::string& name, const std::function<void()>& body);

//! Parses argv with app and runs the chosen subcommand: its exit code (0, or the code of the error a
//! command already reported). A usage error (unknown option, missing argument, an option that does
//! not apply) is one line "skinbank <cmd>: <problem>" and exit code 2; an input file refused by
//! input_file() is one line and exit code 1; --help and --version print and exit 0. With `speak` false
//! (every MPI rank but the first, which all parse the same arguments) the exit codes are the same but
//! nothing of the parsing is printed, so a usage error is said once.
int parse_and_run(CLI::App& app, int argc, char** argv, bool speak = true);

//! What --version prints: "<program> <version>" and a line naming the libraries it runs on with
//! their versions.
std::string version_text(const std::string& program);

//! "skinbank: warning: <message>" on stderr (not for errors: those are thrown).
void warn(const std::string& message);

//! The check of an option naming a file the command reads: it must exist and be a regular file
//! (stream::require_regular_file). A failure is bad input (exit 1), not a usage error.
CLI::Validator input_file();

//! Sets the callback of `cmd`: body run by run_command(name), a non-zero code handed to CLI11.
void on_run(CLI::App& cmd, const std::string& name, std::function<void()> body);

//! JSON output (stdout), indented, invalid UTF-8 replaced.
void say_json(const nlohmann::json& j);

//! Informational output for the user (stdout), e.g. a summary line. Clears a progress line drawn on
//! the terminal first, so the two never share a line.
void say(const std::string& line);

//! A line on stderr (a row's failure in a batch that goes on), after clearing a progress line drawn on
//! the terminal, escaped and cut to one line (stream/message_text.h).
void say_error(const std::string& line);

//! The library names an option in a message as `name`; the command line shows its flag instead (the
//! command's, once its arguments are parsed).
std::string respell(const std::string& message);

using pipeline::format_number;

}  // namespace skinbank::cli

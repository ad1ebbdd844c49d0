#pragma once
// Runs the skinbank command (path in SKINBANK_EXE, set by the test's CMakeLists) and captures its output.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

namespace skinbank::testing {

struct Outcome {
  int code = -1;
  std::string out;  //!< stdout and stderr
};

//! A shell command line; its exit code and what it printed on stdout (add 2>&1 for stderr).
inline Outcome run_shell(const std::string& cmd) {
  Outcome r;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe.get())) > 0) r.out.append(buf.data(), n);
  const int status = pclose(pipe.release());
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

//! `skinbank <args>`; args are passed through the shell, so quote paths with q().
inline Outcome run(const std::string& args) {
  return run_shell(std::string(SKINBANK_EXE) + " " + args + " 2>&1");
}

//! A path quoted for the shell.
inline std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

}  // namespace skinbank::testing

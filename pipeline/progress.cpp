#include "pipeline/progress.h"

#include <cstdio>

namespace skinbank::pipeline {

void Progress::set_label(const std::string&, std::uint64_t) {}
void Progress::advance(std::uint64_t) {}
void Progress::warn(const std::string& message) { std::fprintf(stderr, "warning: %s\n", message.c_str()); }
void Progress::failed(const std::string&) {}

Progress& quiet_progress() {
  static Progress quiet;
  return quiet;
}

}  // namespace skinbank::pipeline

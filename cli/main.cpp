// skinbank: command-line entry point. Each subcommand lives in cli/<name>.cpp. `print` runs in the
// sibling executable skinbank-print (main_print.cpp), which alone links OpenVDB.
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "pipeline/detail/process.h"
#include "stream/partial_files.h"

namespace {

//! Replaces this process with skinbank-print from the same folder, with the same arguments.
int run_print(char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path tool =
      (ec ? std::filesystem::path(argv[0]) : self).parent_path() / "skinbank-print";
  ::execv(tool.c_str(), argv);
  std::fprintf(stderr, "skinbank print: cannot run %s: %s\n", tool.c_str(), std::strerror(errno));
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "print") return run_print(argv);
  skinbank::pipeline::use_one_malloc_arena();
  skinbank::stream::install_interrupt_cleanup();
  CLI::App app{skinbank::cli::kAppDescription};
  app.name("skinbank");
  // Asked only when --version is given: the libraries (HDF5 above all) start when first called.
  app.set_version_flag("--version",
                       std::function<std::string()>([] { return skinbank::cli::version_text("skinbank"); }));
  app.require_subcommand(1);
  skinbank::cli::register_add(app);
  skinbank::cli::register_build(app);
  skinbank::cli::register_list(app);
  skinbank::cli::register_info(app);
  skinbank::cli::register_fit(app);
  skinbank::cli::register_reconstitute(app);
  // Listed for --help; `skinbank print ...` never gets here (run_print).
  app.add_subcommand("print", "Make a closed mesh for 3D printing (shell or solid relief), in mm")
      ->allow_extras();
  skinbank::cli::register_render(app);
  skinbank::cli::register_augment(app);
  skinbank::cli::register_center(app);
  skinbank::cli::register_regions(app);
  skinbank::cli::register_verify(app);
  skinbank::cli::register_landmarks(app);
  skinbank::cli::register_export(app);
  skinbank::cli::register_remove(app);
  skinbank::cli::register_rename(app);
  skinbank::cli::register_merge(app);
  skinbank::cli::register_compact(app);
  skinbank::cli::register_report(app);
  return skinbank::cli::parse_and_run(app, argc, argv);
}

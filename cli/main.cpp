// skinbank: command-line entry point. Each subcommand lives in cmd_<name>.cpp.
#include <CLI/CLI.hpp>

#include "cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"skinbank: fit face scans, bank their 3D skin, reconstitute faces at full resolution"};
  app.set_version_flag("--version", SKINBANK_VERSION);
  app.require_subcommand(1);
  skinbank::cli::register_add(app);
  skinbank::cli::register_list(app);
  skinbank::cli::register_info(app);
  skinbank::cli::register_fit(app);
  skinbank::cli::register_reconstitute(app);
  skinbank::cli::register_print(app);
  skinbank::cli::register_render(app);
  skinbank::cli::register_augment(app);
  skinbank::cli::register_center(app);
  skinbank::cli::register_regions(app);
  skinbank::cli::register_verify(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // the command already said what went wrong
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}

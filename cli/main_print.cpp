// skinbank-print: `skinbank print` (cmd_print.cpp), in its own executable so that only printing
// loads OpenVDB; skinbank runs it with its own arguments (main.cpp), so argv[1] is "print".
#include <CLI/CLI.hpp>

#include "cli/commands.h"
#include "cli/common.h"
#include "stream/partial_files.h"

int main(int argc, char** argv) {
  skinbank::stream::install_interrupt_cleanup();
  CLI::App app{skinbank::cli::kAppDescription};
  app.name("skinbank");
  app.require_subcommand(1);
  skinbank::cli::register_print(app);
  return skinbank::cli::parse_and_run(app, argc, argv);
}

// skinbank-print: `skinbank print` (cmd_print.cpp), in its own executable so that only printing
// loads OpenVDB; skinbank runs it with its own arguments (main.cpp), so argv[1] is "print".
#include <CLI/CLI.hpp>

#include "cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"skinbank: fit face scans, bank their 3D skin, reconstitute faces at full resolution"};
  app.name("skinbank");
  app.require_subcommand(1);
  skinbank::cli::register_print(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // the command already said what went wrong
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}

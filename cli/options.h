#pragma once
// Command-line options shared by several commands, filled straight into the pipeline's options.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <optional>
#include <string>

#include "pipeline/build.h"
#include "pipeline/exaggeration.h"
#include "pipeline/fit.h"
#include "pipeline/option_table.h"
#include "pipeline/reconstitute.h"

namespace skinbank::cli {

//! The flag of one described option on cmd: --NAME (and --ALIAS), or --no-NAME for a flag that is on
//! by default, with help from the description. A value is parsed and checked by the description when
//! the flag is read (a bad one is a usage error naming the flag); `set` stores it.
CLI::Option* add_described_option(CLI::App& cmd, const pipeline::OptionSpec& spec,
                                  const pipeline::OptionValue& default_value,
                                  std::function<void(const pipeline::OptionValue&)> set);

//! The flags of every option of `table` offered on the command line, except those named in `skip`,
//! filling `o` (which must outlive cmd).
template <class O>
void add_table_options(CLI::App& cmd, const pipeline::OptionTable<O>& table, O& o,
                       const std::vector<std::string>& skip = {}) {
  for (const pipeline::Option<O>& opt : table.options) {
    if (!(opt.spec.uses & pipeline::kCommandLine)) continue;
    if (std::find(skip.begin(), skip.end(), opt.spec.name) != skip.end()) continue;
    add_described_option(cmd, opt.spec, table.default_value(opt),
                         [&o, set = opt.set](const pipeline::OptionValue& v) { set(o, v); });
  }
}

//! The bank and manifest of a build (positional bank, --manifest) and the defaults of its rows'
//! columns (the template of a new bank, --stages, --domain-levels, --force).
void add_build_options(CLI::App& cmd, pipeline::BuildOptions& o);

//! Adds --threads N to a subcommand (0 or absent = all cores).
void add_threads_option(CLI::App& cmd, int& threads);

//! --template and --template-landmarks (absent: found by pipeline::find_template), as `add` describes them.
void add_template_options(CLI::App& cmd, std::optional<std::filesystem::path>& mesh,
                          std::optional<std::filesystem::path>& landmarks);

//! The usage rule of the exaggeration options (pipeline::exaggeration_options), for the command's
//! callback: --center, --weights, --regions and --no-intersection-check only apply with --exaggerate
//! (or when factor_elsewhere, e.g. a manifest column, may set the factor). \throw CLI::ValidationError
//! (a usage error) naming the option.
void check_exaggeration_usage(const CLI::App& cmd, bool factor_elsewhere = false);

}  // namespace skinbank::cli

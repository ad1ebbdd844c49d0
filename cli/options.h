#pragma once
// Command-line options shared by several commands, filled straight into the pipeline's options.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <optional>
#include <string>

#include "pipeline/exaggeration.h"
#include "pipeline/fit.h"
#include "pipeline/reconstitute.h"

namespace skinbank::cli {

//! Adds --threads N to a subcommand (0 or absent = all cores).
void add_threads_option(CLI::App& cmd, int& threads);

//! --template and --template-landmarks (absent: found by pipeline::find_template). `what` says what the
//! template is for ("Template mesh", "Template mesh for a new bank").
void add_template_options(CLI::App& cmd, std::optional<std::filesystem::path>& mesh,
                          std::optional<std::filesystem::path>& landmarks, const std::string& what);

//! Adds the fitting options (--landmarks, --landmarks-out, --up, --front, --force, --projection,
//! --max-projection, --proxy-triangles, --normal-agreement, --footprint) to a subcommand.
void add_fit_options(CLI::App& cmd, pipeline::FitJobOptions& o);

//! The exaggeration options as typed; to_options() parses them (after CLI11 has parsed the line).
struct ExaggerationArgs {
  pipeline::ExaggerationOptions options;  //!< factor, regions, check
  std::string center, weights;            //!< "a,b,c" and "nose=1.5,chin=0.5"
  //! \throw InvalidInput on a malformed --weights.
  pipeline::ExaggerationOptions to_options() const;
};
//! --exaggerate, --center, --weights, --regions, --no-intersection-check.
void add_exaggeration_options(CLI::App& cmd, ExaggerationArgs& o);

//! The usage rule of those options, for the command's callback: --center, --weights, --regions and
//! --no-intersection-check only apply with --exaggerate (or when factor_elsewhere, e.g. a manifest
//! column, may set the factor). \throw CLI::ValidationError (a usage error) naming the option.
void check_exaggeration_usage(const CLI::App& cmd, bool factor_elsewhere = false);

//! --outside follow|crop into an Outside.
void add_outside_option(CLI::App& cmd, pipeline::Outside& outside);

}  // namespace skinbank::cli

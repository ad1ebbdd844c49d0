#pragma once
// Each skinbank subcommand lives in cli/<name>.cpp and registers itself on the root app: it parses the
// command line into the options of a pipeline/ operation, calls it and prints its result.
// Conventions for every command: --help (CLI11), --threads N (default: all cores; see options.h),
// a progress line on stderr when it is a terminal, errors as one line "skinbank <cmd>: <message>"
// with exit code 1 (2 for usage errors, from CLI11).
#include <CLI/CLI.hpp>

namespace skinbank::cli {

//! The root app's description (skinbank and skinbank-print).
inline constexpr const char* kAppDescription =
    "skinbank: fit face scans, bank their 3D skin, reconstitute faces at full resolution";

void register_add(CLI::App& app);
void register_list(CLI::App& app);
void register_info(CLI::App& app);
void register_fit(CLI::App& app);
void register_reconstitute(CLI::App& app);
void register_render(CLI::App& app);
void register_print(CLI::App& app);
void register_augment(CLI::App& app);
void register_center(CLI::App& app);
void register_regions(CLI::App& app);
void register_verify(CLI::App& app);
void register_landmarks(CLI::App& app);
void register_export(CLI::App& app);
void register_remove(CLI::App& app);
void register_rename(CLI::App& app);
void register_merge(CLI::App& app);
void register_compact(CLI::App& app);
void register_build(CLI::App& app);
void register_report(CLI::App& app);

}  // namespace skinbank::cli

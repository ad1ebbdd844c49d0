// skinbank augment: resolution augmentation of a low-quality scan (pipeline/augment.h); --keep writes
// the scan's own fit next to the output. --manifest runs many jobs one after the other, reports a
// failed row and goes on, and ends with a summary table.
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/augment.h"
#include "pipeline/operation_options.h"
#include "pipeline/option_table.h"

namespace skinbank::cli {
namespace {

struct AugmentArgs {
  pipeline::AugmentOptions options;
  std::optional<std::filesystem::path> input, manifest;
  std::string skins;
  std::filesystem::path output;
  int threads = 0;
  bool json = false;
};

//! Returns the number of failed manifest rows.
std::size_t run_augment(const AugmentArgs& a) {
  ThreadLimit limit(a.threads);
  const pipeline::AugmentOptions& o = a.options;
  pipeline::Augmenter augmenter(o);
  pipeline::AugmentJob job{
      {}, o.fit.landmarks, pipeline::split_list(a.skins), o.exaggeration.factor, a.output.string(), {}};
  if (a.input) {
    job.input = *a.input;
    if (job.skins.empty()) throw InvalidInput("--skin is required");
    pipeline::AugmentResult r;
    {
      Progress progress("augment " + a.input->filename().string(), 0);
      r = augmenter.run(job, progress);
    }
    if (a.json)
      say_json(pipeline::augment_json(job, r));
    else
      for (const std::string& line : pipeline::augment_lines(job, r)) say(line);
    return 0;
  }
  pipeline::AugmentManifestResult r;
  {
    Progress progress("augment", 0, "skinbank augment: ");
    r = pipeline::augment_manifest(augmenter, *a.manifest, a.output, job, progress);
  }
  if (a.json)
    say_json(pipeline::augment_manifest_json(r));
  else
    say(pipeline::augment_manifest_table(r));
  return r.failed;
}

}  // namespace

void register_augment(CLI::App& app) {
  auto a = std::make_shared<AugmentArgs>();
  CLI::App* cmd = app.add_subcommand(
      "augment", "Raise a low-quality scan to a bank skin's resolution (one output per skin)");
  cmd->add_option("bank", a->options.bank, "Bank file")->required()->check(input_file());
  cmd->add_option("scan", a->input, "Low-quality scan (.ply, .obj, .stl)")->check(input_file());
  cmd->add_option("--manifest", a->manifest,
                  "CSV of jobs: header with input,landmarks,skins,exaggeration,output (paths relative to the "
                  "manifest; outputs relative to -o)")
      ->check(input_file());
  cmd->add_option("--skin", a->skins, "Skins to use, comma-separated (a manifest row's skins column wins)");
  cmd->add_option(
         "-o,--output", a->output,
         "Output mesh; {skin} is replaced by the skin's id (needed for several skins). With --manifest: "
         "the output folder")
      ->required();
  add_table_options(*cmd, pipeline::augment_options(), a->options);
  add_threads_option(*cmd, a->threads);
  cmd->add_flag("--json", a->json, "Print the summary as JSON (with --manifest: one entry per row)");
  cmd->callback([cmd, a] {
    if (a->input.has_value() == a->manifest.has_value())
      throw CLI::ValidationError("--manifest", "give either a scan or --manifest");
    check_exaggeration_usage(*cmd, a->manifest.has_value());
    std::size_t failed = 0;
    const int rc = run_command("augment", [&] { failed = run_augment(*a); });
    if (rc != 0 || failed != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace skinbank::cli

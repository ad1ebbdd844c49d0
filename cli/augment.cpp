// skinbank augment: resolution augmentation of a low-quality scan (pipeline/augment.h); --keep writes
// the scan's own fit next to the output. --manifest runs many jobs one after the other, reports a
// failed row and goes on, and ends with a summary table.
#include <nlohmann/json.hpp>

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/augment.h"
#include "pipeline/operation_options.h"
#include "pipeline/subject_frames.h"
#include "stream/output_guard.h"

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

nlohmann::json result_json(const pipeline::AugmentJob& job, const pipeline::AugmentResult& r) {
  std::vector<std::string> outputs;
  for (const auto& p : r.outputs) outputs.push_back(p.string());
  return {{"input", job.input.string()},
          {"skins", job.skins},
          {"exaggeration", job.exaggeration},
          {"outputs", outputs},
          {"provenance", r.provenance},
          {"scan_triangles", r.scan_triangles},
          {"triangle_count", r.triangles},
          {"fit_rms", r.fit_rms},
          {"refined_vertices", r.refined},
          {"kept_rbf_vertices", r.kept},
          {"fit", r.fit_line},
          {"exaggeration_note", r.exaggeration_note},
          {"seconds", r.seconds}};
}

//! Returns the number of failed manifest rows.
std::size_t run_augment(const AugmentArgs& a) {
  ThreadLimit limit(a.threads);
  const pipeline::AugmentOptions& o = a.options;
  pipeline::Augmenter augmenter(o);

  if (a.input) {
    const pipeline::AugmentJob job{
        *a.input, o.fit.landmarks, pipeline::split_list(a.skins), o.exaggeration.factor, a.output.string(),
        {}};
    if (job.skins.empty()) throw InvalidInput("--skin is required");
    pipeline::AugmentResult r;
    {
      Progress progress("augment " + a.input->filename().string(), 0);
      r = augmenter.run(job, progress);
    }
    if (a.json) {
      say(result_json(job, r).dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
      return 0;
    }
    for (std::size_t i = 0; i < r.outputs.size(); ++i)
      say("wrote " + r.outputs[i].string() + " (skin " + job.skins[i] + ")");
    say("augmented " + a.input->filename().string() + " (" + std::to_string(r.scan_triangles) +
        " triangles): " + std::to_string(r.triangles) + " triangles written; base fit RMS " +
        format_number(r.fit_rms) + " of the scan diagonal, base vertices refined " +
        std::to_string(r.refined) + ", kept at the RBF position " + std::to_string(r.kept) +
        (r.exaggeration_note.empty() ? "" : "; " + r.exaggeration_note) + " in " +
        format_number(r.seconds, 3) + " s");
    say("  " + r.fit_line);
    return 0;
  }

  augmenter.add_input(*a.manifest, "manifest");
  stream::InputFiles({{a.options.bank, "bank"}, {*a.manifest, "manifest"}}).check_output(a.output, "-o");
  std::filesystem::create_directories(a.output);
  pipeline::AugmentJob defaults;
  defaults.skins = pipeline::split_list(a.skins);
  defaults.exaggeration = o.exaggeration.factor;
  const std::vector<pipeline::ManifestRow> rows = pipeline::read_manifest(*a.manifest, a.output, defaults);
  for (const pipeline::ManifestRow& row : rows)
    if (row.job) {
      augmenter.add_input(row.job->input, "scan");
      if (row.job->landmarks) augmenter.add_input(*row.job->landmarks, "landmark file");
    }
  std::vector<pipeline::AugmentResult> results(rows.size());
  std::vector<std::string> errors(rows.size());
  std::size_t failed = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string where = a.manifest->filename().string() + " line " + std::to_string(rows[i].line);
    try {
      if (!rows[i].job) throw InvalidInput(rows[i].error);
      Progress progress("[" + std::to_string(i + 1) + "/" + std::to_string(rows.size()) + "] " +
                            rows[i].job->input.filename().string(),
                        0);
      results[i] = augmenter.run(*rows[i].job, progress);
    } catch (const std::exception& e) {
      errors[i] = e.what();
      if (errors[i].empty()) errors[i] = "failed";
      ++failed;
      std::cerr << "skinbank augment: " << where << ": " << e.what() << "\n";
    }
  }
  if (a.json) {
    nlohmann::json j = nlohmann::json::array();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      nlohmann::json row =
          rows[i].job && errors[i].empty() ? result_json(*rows[i].job, results[i]) : nlohmann::json::object();
      row["line"] = rows[i].line;
      row["ok"] = errors[i].empty();
      if (!errors[i].empty()) row["error"] = errors[i];
      j.push_back(row);
    }
    say(nlohmann::json{{"rows", j}, {"done", rows.size() - failed}, {"failed", failed}}.dump(
        2, ' ', false, nlohmann::json::error_handler_t::replace));
    return failed;
  }
  std::ostringstream t;
  t << std::left << std::setw(6) << "line" << std::setw(28) << "input" << std::setw(20) << "skins"
    << std::setw(8) << "status" << std::right << std::setw(12) << "triangles" << std::setw(12) << "fit RMS"
    << std::setw(9) << "s"
    << "  note\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const pipeline::AugmentResult& r = results[i];
    const bool ok = errors[i].empty();
    std::string input = rows[i].job ? rows[i].job->input.filename().string() : "-";
    std::string skins;
    if (rows[i].job)
      for (const std::string& s : rows[i].job->skins) skins += (skins.empty() ? "" : ",") + s;
    t << std::left << std::setw(6) << rows[i].line << std::setw(28) << input << std::setw(20) << skins
      << std::setw(8) << (ok ? "ok" : "FAILED") << std::right << std::setw(12)
      << (ok ? std::to_string(r.triangles) : "-") << std::setw(12) << (ok ? format_number(r.fit_rms, 3) : "-")
      << std::setw(9) << (ok ? format_number(r.seconds, 3) : "-") << "  "
      << (ok ? r.exaggeration_note : errors[i]) << "\n";
  }
  t << rows.size() - failed << " of " << rows.size() << " rows done, " << failed << " failed";
  say(t.str());
  return failed;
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

// skinbank add: fit a scan, capture its 3D skin, store both in the bank (pipeline/add.h).
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/add.h"
#include "pipeline/operation_options.h"

namespace skinbank::cli {
namespace {

struct AddArgs {
  pipeline::AddOptions add;
  int threads = 0;
  bool json = false;
};

void run_add(const AddArgs& a) {
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads);
  Progress progress("opening bank", 0);
  const pipeline::AddResult r = pipeline::add(a.add, progress);
  const store::SubjectInfo& info = r.info;
  const std::uint64_t mapped = info.mapped_count, covered = info.covered_count;
  const bool two = a.add.stages == 2;
  const double n = double(info.vertex_count);
  if (a.json) {
    nlohmann::json j = {{"id", info.id},
                        {"vertex_count", info.vertex_count},
                        {"triangle_count", info.triangle_count},
                        {"mapped_count", mapped},
                        {"covered_count", covered},
                        {"mapped_fraction", double(mapped) / n},
                        {"mapped_fraction_of_covered", covered ? double(mapped) / double(covered) : 0.0},
                        {"fit_rms", info.fit_rms},
                        {"stages", a.add.stages},
                        {"simplified_vertices", r.simplified_vertices},
                        {"simplified_triangles", r.simplified_triangles},
                        {"simplified_mapped", r.simplified_mapped},
                        {"holes", r.holes},
                        {"outside", r.outside},
                        {"fit_max", info.fit_max},
                        {"landmarks", r.automatic_landmarks ? "automatic" : "given"},
                        {"seconds", r.seconds}};
    if (a.add.unit != pipeline::LengthUnit::Unknown) {
      j["units"] = pipeline::length_unit_name(a.add.unit);
      j["fit_rms_length"] = info.fit_rms * r.scan_diagonal;
      j["fit_max_length"] = info.fit_max * r.scan_diagonal;
    }
    j.update(r.fit_check);
    say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  say("added '" + info.id + "' to " + a.add.bank.string() + ": " + std::to_string(info.vertex_count) +
      " vertices, " + std::to_string(info.triangle_count) + " triangles");
  say("  " + r.fit_summary);
  const std::string unit = pipeline::length_unit_name(a.add.unit);
  const std::string lengths =
      unit.empty() ? std::string()
                   : " (" + format_number(info.fit_rms * r.scan_diagonal, 3) + " " + unit + " / " +
                         format_number(info.fit_max * r.scan_diagonal, 3) + " " + unit + ")";
  say("  fit RMS " + format_number(info.fit_rms) + " / max " + format_number(info.fit_max) +
      " of the scan diagonal" + lengths + "; base vertices refined " + std::to_string(r.refined) + " of " +
      std::to_string(r.base_vertices));
  say("  mapped " + std::to_string(mapped) + " (" + format_number(100.0 * double(mapped) / n) + "% of all, " +
      format_number(covered ? 100.0 * double(mapped) / double(covered) : 0.0) + "% of the " +
      std::to_string(covered) + " inside the " + (two ? "simplified model's" : "base's") + " coverage) in " +
      format_number(r.seconds, 3) + " s");
  if (two)
    say("  two-stage: simplified model of " + std::to_string(r.simplified_triangles) + " triangles, " +
        std::to_string(r.simplified_mapped) + " of its " + std::to_string(r.simplified_vertices) +
        " vertices mapped onto the base (the rest by detail correction)");
}

}  // namespace

void register_add(CLI::App& app) {
  auto a = std::make_shared<AddArgs>();
  pipeline::AddOptions* o = &a->add;
  CLI::App* cmd = app.add_subcommand("add", "Fit a scan, capture its 3D skin and store it in a bank");
  cmd->add_option("bank", o->bank, "Bank file (created if missing)")->required();
  cmd->add_option("scan", o->scan, "Scan mesh (.ply, .obj, .stl)")->required()->check(input_file());
  add_table_options(*cmd, pipeline::add_options(), *o);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  add_threads_option(*cmd, a->threads);
  cmd->callback([a] {
    const int rc = run_command("add", [&] { run_add(*a); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli

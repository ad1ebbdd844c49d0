// skinbank add: fit a scan, capture its 3D skin, store both in the bank (pipeline/add.h).
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/add.h"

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
  cmd->add_option("--id", o->id, "Subject id (default: the scan's file stem)");
  cmd->add_flag("--replace", o->replace, "Replace a subject with the same id");
  cmd->add_option_function<std::string>(
         "--unit", [o](const std::string& v) { o->unit = pipeline::parse_length_unit(v); },
         "The scan's length unit, recorded with the subject (mm, cm or m); fit errors are then also given "
         "in it")
      ->check(CLI::IsMember({"mm", "cm", "m"}));
  add_template_options(*cmd, o->template_mesh, o->template_landmarks, "Template mesh for a new bank");
  add_fit_options(*cmd, o->fit);
  cmd->add_option("--domain-levels", o->domain_levels, "Loop steps from base model to domain (2)")
      ->check(CLI::Range(0, 4));
  cmd->add_option("--tolerance", o->mapping.candidate_tolerance,
                  "Candidate box growth e, relative to the domain diagonal (0.02)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-offset", o->mapping.max_offset,
                  "Largest |d|, relative to the domain diagonal (0.02)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--alpha", o->mapping.alpha, "Lower bound of u, v, u+v (-0.01)");
  cmd->add_option("--beta", o->mapping.beta, "Upper bound of u, v, u+v (1.01)");
  cmd->add_option("--max-error", o->mapping.max_error,
                  "Largest reconstruction error, relative to the diagonal (1e-6)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--neighbours", o->correction.neighbours,
                  "Mapped neighbours per unmapped vertex, the centers of detail correction (12)")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--neighbour-radius", o->correction.radius,
                  "Farthest neighbour, relative to the domain diagonal (0.05)")
      ->check(CLI::PositiveNumber);
  cmd->add_option(
         "--stages", o->stages,
         "1: the scan maps onto the base model's domain; 2: onto a simplified model of the scan, which "
         "maps onto the base (paper 000's two-stage parameterization) (1)")
      ->check(CLI::IsMember({1, 2}));
  cmd->add_option("--simplified-triangles", o->two_stage.triangles,
                  "Size of the two-stage simplified model (2000)")
      ->check(CLI::Range(100, 1000000));
  cmd->add_option("--simplified-levels", o->two_stage.levels,
                  "Loop steps from the simplified model to the domain the scan maps onto (1)")
      ->check(CLI::Range(0, 3));
  cmd->add_option("--chunk", o->chunk, "Vertices per pipeline chunk (8192)")->check(CLI::Range(1, 1 << 24));
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  add_threads_option(*cmd, a->threads);
  cmd->callback([a] {
    const int rc = run_command("add", [&] { run_add(*a); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli

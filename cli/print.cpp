// skinbank print: a scan (or any surface, or a face reconstituted from a bank) made into a closed mesh
// for 3D printing (pipeline/print.h), written as binary STL, PLY, OBJ or 3MF.
#include <filesystem>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "core/errors.h"
#include "pipeline/option_table.h"
#include "pipeline/print.h"
#include "pipeline/print_report.h"

namespace skinbank::cli {
namespace {

struct PrintArgs {
  pipeline::PrintJobOptions options;
  bool allow_shells = false;
  bool json = false;
  int threads = 0;
  // `print bank.h5 --all [--subjects a,b] -o DIR/`: one file per subject, one after the other.
  bool all = false;
  std::string subjects, format = "stl";
};

void run_print(const PrintArgs& a, pipeline::PrintJobOptions o) {
  o.exaggeration.check = false;  // a plain exaggeration of the bank face, as `reconstitute` without weights
  const auto line = [&](const std::string& text) {
    if (!a.json) say(respell(text));
  };
  Progress progress("reading", 0);
  pipeline::PrintJob job(o, progress);
  for (const std::string& l : pipeline::print_estimate_lines(job)) line(l);
  const pipeline::PrintJobResult out = job.run(progress);
  for (const std::string& l : pipeline::print_result_lines(o, out)) line(l);
  if (a.json) say_json(pipeline::print_json(o, job, out));
  if (!out.check) return;
  if (const std::string refused = pipeline::print_refusal(out, a.allow_shells); !refused.empty())
    throw Error(refused);
  line(pipeline::print_passed_line(out));
}

void run_print_all(const PrintArgs& a) {
  pipeline::PrintAllOptions o;
  o.job = a.options;
  o.subjects = pipeline::split_list(a.subjects);
  o.format = a.format;
  const pipeline::PrintAllResult r = pipeline::print_all(
      o, [&](const pipeline::PrintJobOptions& one) { run_print(a, one); },
      [](const std::string& text) { say(respell(text)); });
  say("printed " + std::to_string(r.subjects) + " subjects into " + a.options.output.string());
}

}  // namespace

void register_print(CLI::App& app) {
  auto args = std::make_shared<PrintArgs>();
  CLI::App* cmd =
      app.add_subcommand("print", "Make a closed mesh for 3D printing (shell or solid relief), in mm");
  cmd->add_option("input", args->options.input, "Surface mesh (.ply, .obj, .stl) or a bank (.h5) with --skin")
      ->required()
      ->check(input_file());
  cmd->add_option("-o,--output", args->options.output,
                  "Output mesh: .stl (binary), .ply, .obj or .3mf (mm, with the input's vertex colours) (a "
                  "folder with --all)")
      ->required();
  add_table_options(*cmd, pipeline::print_options(), args->options);
  cmd->add_flag("--all", args->all,
                "Bank input: print every subject (or --subjects) into the folder -o, one by one");
  cmd->add_option("--subjects", args->subjects, "With --all: subject ids, comma-separated (default: all)");
  cmd->add_option("--format", args->format, "With --all: stl (default), ply, obj or 3mf")
      ->check(CLI::IsMember({"stl", "ply", "obj", "3mf"}));
  cmd->add_flag("--allow-shells", args->allow_shells,
                "Let the check pass with more than one separate part (enclosed cavities always pass)");
  cmd->add_flag("--json", args->json, "Print the summary as JSON");
  add_threads_option(*cmd, args->threads);
  cmd->callback([cmd, args] {
    const bool bank_input = cmd->count("--skin") > 0 || cmd->count("--all") > 0;
    if (cmd->count("--shape") > 0 && cmd->count("--skin") == 0)
      throw CLI::ValidationError("--shape", "applies only to a bank input with --skin");
    for (const char* name : {"--exaggerate", "--center"})
      if (cmd->count(name) > 0 && !bank_input)
        throw CLI::ValidationError(name, "applies only to a bank input with --skin or --all");
    if (cmd->count("--center") > 0 && cmd->count("--exaggerate") == 0)
      throw CLI::ValidationError("--center", "applies only with --exaggerate");
    for (const char* name : {"--skin", "--shape"})
      if (cmd->count("--all") > 0 && cmd->count(name) > 0)
        throw CLI::ValidationError(name, "does not apply to --all (each subject's own skin is printed)");
    for (const char* name : {"--subjects", "--format"})
      if (cmd->count(name) > 0 && cmd->count("--all") == 0)
        throw CLI::ValidationError(name, "applies only with --all");
    if ((cmd->count("--height") > 0) == (cmd->count("--scale") > 0))
      throw CLI::ValidationError("--height", "give exactly one of --height and --scale");
    const int code = run_command("print", [&] {
      ThreadLimit limit(args->threads);
      if (args->all)
        run_print_all(*args);
      else
        run_print(*args, args->options);
    });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli

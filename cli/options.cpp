#include "cli/options.h"

#include <cctype>

#include "cli/common.h"
#include "pipeline/operation_options.h"

namespace skinbank::cli {
namespace {

//! The first (long) name of a flag: "--max-offset" of "--max-offset,--tolerance".
std::string first_name(const std::string& names) { return names.substr(0, names.find(',')); }

std::string type_name(const pipeline::OptionSpec& s) {
  switch (s.kind) {
    case pipeline::OptionKind::Integer:
      return "INT";
    case pipeline::OptionKind::Real:
      return "NUMBER";
    case pipeline::OptionKind::Path:
      return "FILE";
    case pipeline::OptionKind::List:
      return "A,B,...";
    case pipeline::OptionKind::Choice: {
      std::string t;
      for (const std::string& c : s.choices) t += (t.empty() ? "" : "|") + c;
      return t;
    }
    default:
      return "TEXT";
  }
}

//! The option of table `t` named `name`, from its description.
template <class O>
void add_one(CLI::App& cmd, const pipeline::OptionTable<O>& t, O& o, const std::string& name) {
  const pipeline::Option<O>* opt = t.find(name);
  add_described_option(cmd, opt->spec, t.default_value(*opt),
                       [&o, set = opt->set](const pipeline::OptionValue& v) { set(o, v); });
}

}  // namespace

CLI::Option* add_described_option(CLI::App& cmd, const pipeline::OptionSpec& spec,
                                  const pipeline::OptionValue& default_value,
                                  std::function<void(const pipeline::OptionValue&)> set) {
  const bool on_by_default =
      spec.kind == pipeline::OptionKind::Flag && default_value == pipeline::OptionValue(true);
  const std::string prefix = on_by_default ? "--no-" : "--";
  std::string names = prefix + pipeline::dashed(spec.name);
  for (const std::string& a : spec.aliases) names += "," + prefix + pipeline::dashed(a);
  std::string help = pipeline::option_help(spec, default_value);
  if (spec.kind == pipeline::OptionKind::Flag) {
    if (on_by_default && !help.empty())
      help = "Do not " + std::string(1, char(std::tolower(help[0]))) + help.substr(1);
    return cmd.add_flag_callback(
        names, [set, on_by_default] { set(!on_by_default); }, help);
  }
  const std::string flag = first_name(names);
  CLI::Option* opt = cmd.add_option_function<std::string>(
      names,
      [spec, set, flag](const std::string& text) {
        try {
          set(pipeline::parse_option_text(spec, text));
        } catch (const pipeline::OptionError& e) {
          throw CLI::ValidationError(flag, e.problem());
        }
      },
      help);
  if (spec.reads_file)
    opt->check(input_file());  // its name says FILE
  else
    opt->type_name(type_name(spec));
  return opt;
}

void add_threads_option(CLI::App& cmd, int& threads) {
  cmd.add_option("--threads", threads, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
}

void add_template_options(CLI::App& cmd, std::optional<std::filesystem::path>& mesh,
                          std::optional<std::filesystem::path>& landmarks) {
  const auto& t = pipeline::add_options();
  for (const char* name : {"template", "template_landmarks"}) {
    const pipeline::Option<pipeline::AddOptions>* opt = t.find(name);
    auto* target = std::string(name) == "template" ? &mesh : &landmarks;
    add_described_option(cmd, opt->spec, {}, [target](const pipeline::OptionValue& v) {
      *target = std::filesystem::path(std::get<std::string>(v));
    });
  }
}

void check_exaggeration_usage(const CLI::App& cmd, bool factor_elsewhere) {
  if (factor_elsewhere || cmd.count("--exaggerate") > 0) return;
  for (const char* name : {"--center", "--weights", "--regions", "--no-intersection-check"})
    if (cmd.count(name) > 0) throw CLI::ValidationError(name, "applies only with --exaggerate");
}

void add_build_options(CLI::App& cmd, pipeline::BuildOptions& o) {
  pipeline::AddOptions& d = o.defaults;
  cmd.add_option("bank", o.bank, "Bank file (created if missing)")->required();
  std::string columns = "id, scan";
  for (const std::string& c : pipeline::add_options().names(pipeline::kManifest)) columns += ", " + c;
  cmd.add_option("--manifest", o.manifest,
                 "CSV with a header: id, scan and any of the columns " + columns +
                     " (paths relative to the manifest; an empty field takes the flag's value)")
      ->required()
      ->check(input_file());
  add_template_options(cmd, d.template_mesh, d.template_landmarks);
  const auto& t = pipeline::add_options();
  for (const char* name : {"stages", "domain_levels", "force"}) add_one(cmd, t, d, name);
}

}  // namespace skinbank::cli

// skinbank augment: resolution augmentation of a low-quality scan (paper 002): fit the template to the
// scan (its base model; holes keep the RBF position, outliers are rejected by the refinement's
// distance threshold and normal agreement), optionally exaggerate it, and reconstitute one or more
// bank skins on it. The scan's own fit is not stored in the bank; --keep writes it next to the output.
// --manifest runs many jobs one after the other (bounded memory: one scan, one base, one streamed
// output at a time), reports a failed row and goes on, and ends with a summary table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/exaggeration_job.h"
#include "cli/fit_job.h"
#include "cli/reconstitute_job.h"
#include "cli/subject_frames.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"

namespace skinbank::cli {
namespace {

struct AugmentOptions {
  std::filesystem::path bank;
  std::optional<std::filesystem::path> input, manifest;
  std::string skins;
  std::filesystem::path output;
  bool keep = false;
  FitJobOptions fit;
  ExaggerationOptions exaggeration;
  std::size_t chunk = 1 << 16;
  int threads = 0;
};

struct Job {
  std::filesystem::path input;
  std::optional<std::filesystem::path> landmarks;
  std::vector<std::string> skins;
  double exaggeration = 0;
  std::string output;  //!< may hold {skin}
};

struct JobResult {
  bool ok = false;
  std::string error;
  std::uint64_t scan_triangles = 0, triangles = 0;
  double fit_rms = 0, seconds = 0;  // fit RMS relative to the scan diagonal
  std::size_t refined = 0, kept = 0;
  std::vector<std::filesystem::path> outputs;
  std::string exaggeration_note;
  std::string fit_line;  // how the landmarks were found and the fit judged (describe_fit)
};

std::filesystem::path expand(const std::string& pattern, const std::string& skin) {
  std::string out = pattern;
  for (std::size_t at; (at = out.find("{skin}")) != std::string::npos;) out.replace(at, 6, skin);
  return out;
}

//! Where --keep writes the base model: the output with {skin} -> "base", else <stem>_base<ext>.
std::filesystem::path keep_path(const std::string& pattern, const char* what, const char* ext) {
  std::filesystem::path p = pattern.find("{skin}") != std::string::npos ? expand(pattern, what) : std::filesystem::path(pattern);
  if (pattern.find("{skin}") == std::string::npos) p.replace_filename(p.stem().string() + "_" + what + p.extension().string());
  return p.replace_extension(ext);
}

JobResult run_job(const AugmentOptions& o, const store::Bank& bank, const store::TemplateRecord& tmpl, const Job& job,
                  Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  JobResult r;
  if (job.skins.empty()) throw InvalidInput("no skin given");
  if (job.skins.size() > 1 && job.output.find("{skin}") == std::string::npos)
    throw InvalidInput("several skins need {skin} in the output name (" + job.output + ")");
  std::uint32_t levels = 0;
  for (std::size_t i = 0; i < job.skins.size(); ++i) {
    const store::SubjectInfo info = bank.info(job.skins[i]);  // throws for an unknown skin, before any work
    if (i == 0) levels = info.base_loop_levels;
    if (info.base_loop_levels != levels)
      throw InvalidInput("skins '" + job.skins[0] + "' and '" + job.skins[i] + "' have base models of different levels");
  }
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(levels), 0);

  FitJobOptions fit_options = o.fit;
  fit_options.scan = job.input;
  fit_options.landmarks = job.landmarks;
  fit_options.base_levels = int(levels);
  if (o.keep) fit_options.landmarks_out = keep_path(job.output, "landmarks", ".csv");
  const FitJobResult fit = run_fit(tmpl, hierarchy, fit_options, &progress);
  r.scan_triangles = fit.scan_triangles;
  r.fit_rms = fit.distances.rms / fit.scan_diagonal;
  r.fit_line = describe_fit(fit);
  r.refined = fit.fit.projected;
  r.kept = fit.fit.kept;
  if (o.keep) stream::write_mesh(keep_path(job.output, "base", ".ply"), Mesh{fit.fit.base, hierarchy.base_faces()});

  FramedBase shape{fit.fit.base, fit.fit.to_scan};
  ExaggerationOptions ex = o.exaggeration;
  ex.factor = job.exaggeration;
  if (ex.factor != 0) {
    progress.set_label("exaggerating");
    const Exaggerator exaggerator(bank, tmpl, hierarchy, ex);
    const ExaggerationReport e = exaggerator.apply(shape, job.input.filename().string());
    if (e.checked && !e.safe.requested_ok)
      r.exaggeration_note = "self-intersects; largest safe factor " + format_number(e.safe.largest_safe);
  }
  for (const std::string& skin : job.skins) {
    progress.set_label("reconstituting " + skin);
    ReconstituteOptions ro;
    ro.bank = o.bank;
    ro.output = expand(job.output, skin);
    ro.skin = skin;
    ro.shape = "<" + job.input.filename().string() + ">";  // not a subject id: the fresh fit's frame
    ro.base = shape;
    ro.chunk = o.chunk;
    if (!ro.output.parent_path().empty()) std::filesystem::create_directories(ro.output.parent_path());
    const ReconstituteSummary s = reconstitute_to_file(ro);
    r.triangles += s.triangles;
    r.outputs.push_back(ro.output);
  }
  r.ok = true;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

// ---- manifest: CSV with a header (input, landmarks, skins, exaggeration, output) ----

std::vector<std::string> split_csv_line(const std::string& line, const std::filesystem::path& file, std::size_t number) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        out.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else if (c != '\r') {
      out.back() += c;
    }
  }
  if (quoted) throw FormatError(file.string(), FormatError::Unit::Line, number, "unterminated quote");
  for (std::string& f : out) {  // trim
    const std::size_t a = f.find_first_not_of(" \t"), b = f.find_last_not_of(" \t");
    f = a == std::string::npos ? std::string() : f.substr(a, b - a + 1);
  }
  return out;
}

struct ManifestRow {
  std::size_t line = 0;
  std::optional<Job> job;  //!< empty when the row itself is malformed
  std::string error;
};

std::vector<ManifestRow> read_manifest(const std::filesystem::path& path, const AugmentOptions& o) {
  std::ifstream f(path);
  if (!f) throw FormatError(path.string(), "cannot open");
  const std::filesystem::path dir = path.parent_path();
  auto resolve = [&](const std::string& p) { return std::filesystem::path(p).is_absolute() ? std::filesystem::path(p) : dir / p; };
  std::string line;
  std::size_t number = 0;
  std::vector<std::string> header;
  std::vector<ManifestRow> rows;
  static const std::vector<std::string> known = {"input", "landmarks", "skins", "exaggeration", "output"};
  while (std::getline(f, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    std::vector<std::string> fields = split_csv_line(line, path, number);
    if (header.empty()) {
      header = fields;
      for (const std::string& h : header)
        if (std::find(known.begin(), known.end(), h) == known.end())
          throw FormatError(path.string(), FormatError::Unit::Line, number,
                            "unknown column '" + h + "' (columns: input, landmarks, skins, exaggeration, output)");
      if (std::find(header.begin(), header.end(), "input") == header.end())
        throw FormatError(path.string(), FormatError::Unit::Line, number, "the header has no 'input' column");
      continue;
    }
    ManifestRow row;
    row.line = number;
    try {
      if (fields.size() != header.size())
        throw InvalidInput(std::to_string(fields.size()) + " fields, the header has " + std::to_string(header.size()));
      Job job;
      job.skins = split_list(o.skins);
      job.exaggeration = o.exaggeration.factor;
      for (std::size_t i = 0; i < header.size(); ++i) {
        const std::string& v = fields[i];
        if (header[i] == "input") {
          if (v.empty()) throw InvalidInput("empty input");
          job.input = resolve(v);
        } else if (header[i] == "landmarks") {
          if (!v.empty()) job.landmarks = resolve(v);
        } else if (header[i] == "skins") {
          if (!v.empty()) {
            std::string list = v;
            std::replace(list.begin(), list.end(), ';', ',');
            job.skins = split_list(list);
          }
        } else if (header[i] == "exaggeration") {
          if (!v.empty()) {
            char* end = nullptr;
            job.exaggeration = std::strtod(v.c_str(), &end);
            if (*end != '\0' || !std::isfinite(job.exaggeration))
              throw InvalidInput("exaggeration '" + v + "' is not a number");
          }
        } else if (header[i] == "output") {
          if (!v.empty()) job.output = std::filesystem::path(v).is_absolute() ? v : (o.output / v).string();
        }
      }
      if (job.output.empty())
        job.output = (o.output / (job.input.stem().string() + (job.skins.size() > 1 ? "_{skin}" : "_" + (job.skins.empty() ? std::string() : job.skins[0])) + ".ply")).string();
      row.job = std::move(job);
    } catch (const std::exception& e) {
      row.error = e.what();
    }
    rows.push_back(std::move(row));
  }
  if (header.empty()) throw FormatError(path.string(), "empty manifest (no header)");
  return rows;
}

//! Returns the number of failed manifest rows.
std::size_t run_augment(const AugmentOptions& o) {
  ThreadLimit limit(o.threads);
  if (o.input.has_value() == o.manifest.has_value())
    throw InvalidInput("give either a scan or --manifest");
  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  const store::TemplateRecord tmpl = bank.read_template();

  if (o.input) {
    Job job{*o.input, o.fit.landmarks, split_list(o.skins), o.exaggeration.factor, o.output.string()};
    if (job.skins.empty()) throw InvalidInput("--skin is required");
    JobResult r;
    {
      Progress progress("augment " + o.input->filename().string(), 0);
      r = run_job(o, bank, tmpl, job, progress);
    }
    for (std::size_t i = 0; i < r.outputs.size(); ++i)
      say("wrote " + r.outputs[i].string() + " (skin " + job.skins[i] + ")");
    say("augmented " + o.input->filename().string() + " (" + std::to_string(r.scan_triangles) + " triangles): " +
        std::to_string(r.triangles) + " triangles written; base fit RMS " + format_number(r.fit_rms) +
        " of the scan diagonal, base vertices refined " + std::to_string(r.refined) + ", kept at the RBF position " +
        std::to_string(r.kept) + (r.exaggeration_note.empty() ? "" : "; " + r.exaggeration_note) + " in " +
        format_number(r.seconds, 3) + " s");
    say("  " + r.fit_line);
    return 0;
  }

  std::filesystem::create_directories(o.output);
  const std::vector<ManifestRow> rows = read_manifest(*o.manifest, o);
  std::vector<JobResult> results(rows.size());
  std::size_t failed = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string where = o.manifest->filename().string() + " line " + std::to_string(rows[i].line);
    JobResult& r = results[i];
    try {
      if (!rows[i].job) throw InvalidInput(rows[i].error);
      Progress progress("[" + std::to_string(i + 1) + "/" + std::to_string(rows.size()) + "] " +
                            rows[i].job->input.filename().string(), 0);
      r = run_job(o, bank, tmpl, *rows[i].job, progress);
    } catch (const std::exception& e) {
      r.ok = false;
      r.error = e.what();
      ++failed;
      std::cerr << "skinbank augment: " << where << ": " << e.what() << "\n";
    }
  }
  std::ostringstream t;
  t << std::left << std::setw(6) << "line" << std::setw(28) << "input" << std::setw(20) << "skins" << std::setw(8)
    << "status" << std::right << std::setw(12) << "triangles" << std::setw(12) << "fit RMS" << std::setw(9) << "s"
    << "  note\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const JobResult& r = results[i];
    std::string input = rows[i].job ? rows[i].job->input.filename().string() : "-";
    std::string skins;
    if (rows[i].job)
      for (const std::string& s : rows[i].job->skins) skins += (skins.empty() ? "" : ",") + s;
    t << std::left << std::setw(6) << rows[i].line << std::setw(28) << input << std::setw(20) << skins << std::setw(8)
      << (r.ok ? "ok" : "FAILED") << std::right << std::setw(12) << (r.ok ? std::to_string(r.triangles) : "-")
      << std::setw(12) << (r.ok ? format_number(r.fit_rms, 3) : "-") << std::setw(9) << (r.ok ? format_number(r.seconds, 3) : "-") << "  "
      << (r.ok ? r.exaggeration_note : r.error) << "\n";
  }
  t << rows.size() - failed << " of " << rows.size() << " rows done, " << failed << " failed";
  say(t.str());
  return failed;
}

}  // namespace

void register_augment(CLI::App& app) {
  auto o = std::make_shared<AugmentOptions>();
  CLI::App* cmd = app.add_subcommand("augment", "Raise a low-quality scan to a bank skin's resolution (one output per skin)");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(CLI::ExistingFile);
  cmd->add_option("scan", o->input, "Low-quality scan (.ply, .obj, .stl)")->check(CLI::ExistingFile);
  cmd->add_option("--manifest", o->manifest,
                  "CSV of jobs: header with input,landmarks,skins,exaggeration,output (paths relative to the "
                  "manifest; outputs relative to -o)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--skin", o->skins, "Skins to use, comma-separated (a manifest row's skins column wins)");
  cmd->add_option("-o,--output", o->output,
                  "Output mesh; {skin} is replaced by the skin's id (needed for several skins). With --manifest: "
                  "the output folder")
      ->required();
  cmd->add_flag("--keep", o->keep, "Also write the scan's base model (<output>_base.ply) and landmarks (_landmarks.csv)");
  add_fit_options(*cmd, o->fit);
  add_exaggeration_options(*cmd, o->exaggeration);
  cmd->add_option("--chunk", o->chunk, "Vertices per pipeline chunk (65536)")->check(CLI::Range(1, 1 << 24));
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    std::size_t failed = 0;
    const int rc = run_command("augment", [&] { failed = run_augment(*o); });
    if (rc != 0 || failed != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace skinbank::cli

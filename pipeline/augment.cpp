// The augment operation (paper 002) and its manifests of many jobs.
#include "pipeline/augment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <memory>
#include <sstream>

#include "pipeline/bank_contents.h"
#include "pipeline/detail/subject_frames.h"
#include "pipeline/operation_options.h"
#include "pipeline/summary.h"
#include "store/bank.h"
#include "stream/csv_line.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {
namespace {

std::filesystem::path expand(const std::string& pattern, const std::string& skin) {
  std::string out = pattern;
  for (std::size_t at; (at = out.find("{skin}")) != std::string::npos;) out.replace(at, 6, skin);
  return out;
}

//! Where `keep` writes the base model: the output with {skin} -> "base", else <stem>_base<ext>.
std::filesystem::path keep_path(const std::string& pattern, const char* what, const char* ext) {
  std::filesystem::path p =
      pattern.find("{skin}") != std::string::npos ? expand(pattern, what) : std::filesystem::path(pattern);
  if (pattern.find("{skin}") == std::string::npos)
    p.replace_filename(p.stem().string() + "_" + what + p.extension().string());
  return p.replace_extension(ext);
}

}  // namespace

Augmenter::Augmenter(const AugmentOptions& options)
    : o_(options),
      bank_(store::Bank::open(o_.bank, store::OpenMode::ReadOnly)),
      tmpl_(bank_.read_template()) {
  add_read_files(inputs_, o_.bank, "bank");
  if (o_.exaggeration.regions) inputs_.add(*o_.exaggeration.regions, "regions file");
  if (o_.fit.landmarks) inputs_.add(*o_.fit.landmarks, "landmark file");
}

void Augmenter::add_input(const std::filesystem::path& input, const std::string& what) {
  inputs_.add(input, what);
}

void Augmenter::check_job(const AugmentJob& job) const {
  stream::InputFiles inputs = inputs_;
  inputs.add(job.input, "scan");
  if (job.landmarks) inputs.add(*job.landmarks, "landmark file");
  augment_options().validate(o_);
  augment_job_options().validate(job);
  if (job.skins.empty()) throw OptionError("skin", "no skin given");
  if (job.skins.size() > 1 && job.output.find("{skin}") == std::string::npos)
    throw InvalidInput("several skins need {skin} in the output name (" + job.output + ")");
  // Every file this job writes, checked before any work.
  std::vector<std::pair<std::filesystem::path, std::string>> outputs;
  for (const std::string& skin : job.skins) outputs.emplace_back(expand(job.output, skin), "the output");
  if (o_.keep) {
    outputs.emplace_back(keep_path(job.output, "landmarks", ".csv"), "`keep`");
    outputs.emplace_back(keep_path(job.output, "base", ".ply"), "`keep`");
  }
  for (const auto& [path, option] : outputs) {
    // The path is already the folder joined with the manifest's name; made absolute, path_inside
    // checks it as it is rather than joining the folder a second time.
    if (job.output_dir) stream::path_inside(*job.output_dir, std::filesystem::absolute(path));
    inputs.check_output(path, option);
  }
  if (o_.fit.landmarks_out) inputs.check_output(*o_.fit.landmarks_out, "`landmarks_out`");
}

std::uint32_t Augmenter::skin_levels(const AugmentJob& job) const {
  std::uint32_t levels = 0;
  for (std::size_t i = 0; i < job.skins.size(); ++i) {
    const store::SubjectInfo info = bank_.info(job.skins[i]);  // throws for an unknown skin, before any work
    if (i == 0) levels = info.base_loop_levels;
    if (info.base_loop_levels != levels)
      throw InvalidInput("skins '" + job.skins[0] + "' and '" + job.skins[i] +
                         "' have base models of different levels");
  }
  return levels;
}

FramedBase Augmenter::fit_job(const AugmentJob& job, const SubdivisionHierarchy& hierarchy,
                              Progress& progress, AugmentResult& r) const {
  FitJobOptions fit_options = o_.fit;
  fit_options.scan = job.input;
  fit_options.landmarks = job.landmarks;
  fit_options.base_levels = hierarchy.base_levels();
  validate(fit_options);
  if (o_.keep) fit_options.landmarks_out = keep_path(job.output, "landmarks", ".csv");
  const FitJobResult fit = run_fit(tmpl_, hierarchy, fit_options, &progress);
  r.scan_triangles = fit.scan_triangles;
  r.fit_rms = fit.distances.rms / fit.scan_diagonal;
  r.fit_line = describe_fit(fit);
  r.refined = fit.fit.projected;
  r.kept = fit.fit.kept;
  if (o_.keep)
    stream::write_mesh(keep_path(job.output, "base", ".ply"), Mesh{fit.fit.base, hierarchy.base_faces()});
  return {fit.fit.base, fit.fit.to_scan};
}

void Augmenter::reconstitute_skins(const AugmentJob& job, const FramedBase& shape,
                                   const ExaggerationOptions& ex, Progress& progress,
                                   AugmentResult& r) const {
  for (const std::string& skin : job.skins) {
    progress.set_label("reconstituting " + skin);
    ReconstituteOptions ro;
    ro.bank = o_.bank;
    ro.output = expand(job.output, skin);
    ro.skin = skin;
    ro.shape = "<" + job.input.filename().string() + ">";  // not a subject id: the fresh fit's frame
    ro.base = shape;
    ro.base_description = "shape: the base model fitted to " + job.input.filename().string();
    if (const std::string e = describe_exaggeration(ex, bank_); !e.empty()) ro.base_description += ", " + e;
    ro.chunk = o_.chunk;
    ro.outside = o_.outside;
    if (!ro.output.parent_path().empty()) std::filesystem::create_directories(ro.output.parent_path());
    const ReconstituteResult s = reconstitute_to_file(ro, progress);
    r.triangles += s.triangles;
    r.outputs.push_back(ro.output);
    r.provenance.push_back(s.provenance);
  }
}

AugmentResult Augmenter::run(const AugmentJob& job, Progress& progress) const {
  const auto start = std::chrono::steady_clock::now();
  AugmentResult r;
  check_job(job);
  const SubdivisionHierarchy hierarchy(tmpl_.mesh, int(skin_levels(job)), 0);
  FramedBase shape = fit_job(job, hierarchy, progress, r);
  ExaggerationOptions ex = o_.exaggeration;
  ex.factor = job.exaggeration;
  if (ex.factor != 0) {
    progress.set_label("exaggerating");
    const Exaggerator exaggerator(bank_, tmpl_, hierarchy, ex);
    const ExaggerationReport e = exaggerator.apply(shape, job.input.filename().string(), progress);
    if (e.checked && !e.safe.requested_ok)
      r.exaggeration_note = "self-intersects; largest safe factor " + format_number(e.safe.largest_safe);
  }
  reconstitute_skins(job, shape, ex, progress, r);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

std::vector<ManifestRow> read_manifest(const std::filesystem::path& path,
                                       const std::filesystem::path& output_dir, const AugmentJob& defaults) {
  const std::filesystem::path dir = path.parent_path();
  auto resolve = [&](const std::string& p) {
    return std::filesystem::path(p).is_absolute() ? std::filesystem::path(p) : dir / p;
  };
  const OptionTable<AugmentJob>& columns = augment_job_options();
  std::string column_names;
  for (const std::string& c : columns.names(kManifest))
    column_names += (column_names.empty() ? "" : ", ") + c;
  std::vector<std::string> header;
  std::vector<ManifestRow> rows;
  for (const auto& [number, fields] : stream::read_csv_lines(path)) {
    if (header.empty()) {
      header = fields;
      for (const std::string& h : header) {
        const Option<AugmentJob>* column = columns.find(h);
        if (!column || !(column->spec.uses & kManifest))
          throw FormatError(path.string(), FormatError::Unit::Line, number,
                            "unknown column '" + h + "' (columns: " + column_names + ")");
      }
      if (std::find(header.begin(), header.end(), "input") == header.end())
        throw FormatError(path.string(), FormatError::Unit::Line, number, "the header has no 'input' column");
      continue;
    }
    ManifestRow row;
    row.line = number;
    try {
      if (fields.size() != header.size())
        throw InvalidInput(std::to_string(fields.size()) + " fields, the header has " +
                           std::to_string(header.size()));
      AugmentJob job;
      job.skins = defaults.skins;
      job.exaggeration = defaults.exaggeration;
      for (std::size_t i = 0; i < header.size(); ++i) {
        const std::string& name = columns.find(header[i])->spec.name;
        std::string v = fields[i];
        if (name == "input" && v.empty()) throw InvalidInput("empty input");
        if (v.empty()) continue;  // the default
        if (name == "input" || name == "landmarks") v = resolve(v).string();
        if (name == "output") v = stream::path_inside(output_dir, v).string();
        if (name == "skin") std::replace(v.begin(), v.end(), ';', ',');
        try {
          columns.set_text(job, name, v);
        } catch (const OptionError& e) {  // the column as the manifest spells it
          throw InvalidInput("column " + header[i] + ": " + e.problem());
        }
      }
      if (job.output.empty())
        job.output =
            (output_dir /
             (job.input.stem().string() +
              (job.skins.size() > 1 ? "_{skin}" : "_" + (job.skins.empty() ? std::string() : job.skins[0])) +
              ".ply"))
                .string();
      job.output_dir = output_dir;
      row.job = std::move(job);
    } catch (const std::exception& e) {
      row.error = e.what();
    }
    rows.push_back(std::move(row));
  }
  if (header.empty()) throw FormatError(path.string(), "empty manifest (no header)");
  return rows;
}

AugmentManifestResult augment_manifest(Augmenter& augmenter, const std::filesystem::path& manifest,
                                       const std::filesystem::path& output_dir, const AugmentJob& defaults,
                                       Progress& progress) {
  augmenter.add_input(manifest, "manifest");
  stream::InputFiles({{augmenter.options().bank, "bank"}, {manifest, "manifest"}})
      .check_output(output_dir, "`output`");
  std::filesystem::create_directories(output_dir);
  const std::vector<ManifestRow> rows = read_manifest(manifest, output_dir, defaults);
  for (const ManifestRow& row : rows)
    if (row.job) {
      augmenter.add_input(row.job->input, "scan");
      if (row.job->landmarks) augmenter.add_input(*row.job->landmarks, "landmark file");
    }
  AugmentManifestResult result;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    AugmentRowResult& r = result.rows.emplace_back();
    r.line = rows[i].line;
    r.job = rows[i].job;
    try {
      if (!rows[i].job) throw InvalidInput(rows[i].error);
      progress.set_label("[" + std::to_string(i + 1) + "/" + std::to_string(rows.size()) + "] " +
                         rows[i].job->input.filename().string());
      r.result = augmenter.run(*rows[i].job, progress);
    } catch (const std::exception& e) {
      r.error = e.what();
      if (r.error.empty()) r.error = "failed";
      ++result.failed;
      progress.failed(manifest.filename().string() + " line " + std::to_string(rows[i].line) + ": " +
                      e.what());
    }
  }
  return result;
}

}  // namespace skinbank::pipeline

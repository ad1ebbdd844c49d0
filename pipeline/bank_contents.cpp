#include "pipeline/bank_contents.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>

#include "core/json_text.h"
#include "pipeline/detail/subject_frames.h"
#include "stream/mesh_reader.h"

namespace skinbank::pipeline {
namespace {}  // namespace

nlohmann::json landmarks_json(const store::LandmarkRecord& l) {
  nlohmann::json points = nlohmann::json::object();
  for (std::size_t k = 0; k < l.names.size(); ++k)
    points[l.names[k]] = {l.positions[k].x, l.positions[k].y, l.positions[k].z};
  return points;
}

nlohmann::json subject_json(const store::SubjectInfo& i) {
  const auto& r = i.to_scan.rotation;  // row-major
  const nlohmann::json rotation = {{r[0], r[1], r[2]}, {r[3], r[4], r[5]}, {r[6], r[7], r[8]}};
  nlohmann::json params;
  try {
    params = parse_json(i.parameters_json.empty() ? "{}" : i.parameters_json, "attribute 'parameters'");
  } catch (const FormatError& e) {
    params = std::string("(unreadable: ") + e.what() + ")";
  }
  nlohmann::json j = {
      {"id", i.id},
      {"source_file", i.source_file},
      {"source_hash", i.source_hash},
      {"vertex_count", i.vertex_count},
      {"triangle_count", i.triangle_count},
      {"mapped_count", i.mapped_count},
      {"covered_count", i.covered_count},
      {"mapped_fraction", i.vertex_count ? double(i.mapped_count) / double(i.vertex_count) : 0.0},
      {"mapped_fraction_of_covered",
       i.covered_count ? double(i.mapped_count) / double(i.covered_count) : 0.0},
      {"base_loop_levels", i.base_loop_levels},
      {"domain_levels", i.domain_levels},
      {"fit_rms", i.fit_rms},
      {"fit_max", i.fit_max},
      {"to_scan",
       {{"scale", i.to_scan.scale}, {"rotation", rotation}, {"translation", i.to_scan.translation}}},
      {"parameters", params},
      {"tool_version", i.tool_version},
      {"created_utc", i.created_utc},
      {"landmark_method", i.landmark_method.empty() ? nlohmann::json() : nlohmann::json(i.landmark_method)},
      {"fit_quality", json_number(i.fit_quality)},
      {"fit_coverage", json_number(i.fit_coverage)},
      {"landmark_residual", json_number(i.landmark_residual)},
      {"detection_score", json_number(i.detection_score)},
      {"forced", i.forced}};
  // A subject stored with its unit: the fit's errors also as lengths in that unit.
  if (params.is_object() && params.contains("units") && params["units"].is_string() &&
      params.contains("scan_diagonal") && params["scan_diagonal"].is_number()) {
    const double diagonal = params["scan_diagonal"].get<double>();
    j["units"] = params["units"];
    j["fit_rms_length"] = i.fit_rms * diagonal;
    j["fit_max_length"] = i.fit_max * diagonal;
  }
  return j;
}

void add_read_files(stream::InputFiles& inputs, const std::filesystem::path& path, const std::string& what) {
  inputs.add(path, what);
  char signature[8] = {};
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return;  // never opened: a FIFO would block
  std::ifstream(path, std::ios::binary).read(signature, sizeof signature);
  if (std::memcmp(signature, "\x89HDF\r\n\x1a\n", 8) != 0) return;
  try {
    const store::Bank bank = store::Bank::open(path, store::OpenMode::ReadOnly);
    for (const std::string& id : bank.list())
      if (const std::optional<store::SubjectLink> link = bank.link_of(id))
        inputs.add(link->resolved, "shard of " + path.string());
  } catch (const Error&) {
    // Not a bank after all, or damaged: reading it fails with its own message.
  }
}

std::vector<std::string> list_subjects(const std::filesystem::path& bank) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).list();
}

std::vector<ListedSubject> subject_infos(const std::filesystem::path& bank) {
  const store::Bank b = store::Bank::open(bank, store::OpenMode::ReadOnly);
  const std::vector<std::string> ids = b.list();
  std::vector<ListedSubject> infos(ids.size());
  // The subjects stored here are read here; those linked into other banks are read from their bank,
  // each opened once for all of its subjects (through the links, every subject would open its bank
  // again), after the same checks as a read through the link.
  std::map<std::filesystem::path, std::vector<std::size_t>> linked;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    ListedSubject& s = infos[k];
    s.id = ids[k];
    try {
      if (const std::optional<store::SubjectLink> link = b.link_of(s.id)) {
        if (const std::string problem = b.link_problem(s.id); !problem.empty())
          throw StoreError(bank.string() + ": subject '" + s.id + "' is a link into " +
                           link->resolved.string() + ", " + problem);
        linked[link->resolved].push_back(k);
        continue;
      }
      s.info = b.info(s.id);
    } catch (const StoreError& e) {
      s.problem = e.what();
    }
  }
  for (const auto& [file, rows] : linked) {
    std::optional<store::Bank> other;
    std::string opening;
    try {
      other.emplace(store::Bank::open(file, store::OpenMode::ReadOnly));
    } catch (const StoreError& e) {
      opening = e.what();
    }
    for (std::size_t k : rows) {
      ListedSubject& s = infos[k];
      try {
        if (!other) throw StoreError(opening);
        s.info = other->info(s.id);
      } catch (const StoreError& e) {
        s.problem = bank.string() + ": subject '" + s.id + "' is a link into " + file.string() +
                    ", which cannot be opened: " + e.what();
      }
    }
  }
  return infos;
}

store::TemplateRecord read_template(const std::filesystem::path& bank) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).read_template();
}

nlohmann::json subject_json(const store::Bank& bank, const std::string& id) {
  nlohmann::json j = subject_json(bank.info(id));
  const store::LandmarkRecord landmarks = bank.landmarks(id);
  j["landmarks"] = landmarks.names.empty() ? nlohmann::json() : landmarks_json(landmarks);
  // The scan's attributes kept with the subject ("none" when there are none).
  j["attributes"] = stream::describe(bank.attributes(id));
  const store::SubjectInfo info = bank.info(id);
  if (!info.texture_source.empty()) j["texture_source"] = info.texture_source;
  return j;
}

nlohmann::json subject_json(const std::filesystem::path& bank, const std::string& id) {
  return subject_json(store::Bank::open(bank, store::OpenMode::ReadOnly), id);
}

Mesh read_base(const std::filesystem::path& bank, const std::string& id) {
  return read_base(store::Bank::open(bank, store::OpenMode::ReadOnly), id, LandmarkFrame::Scan);
}

Mesh read_base(const store::Bank& bank, const std::string& id, LandmarkFrame frame) {
  const store::SubjectReader reader = bank.open_subject(id);
  Mesh mesh{reader.base_vertices(), reader.base_faces()};
  if (frame == LandmarkFrame::Normalized) {
    const SimilarityTransform to_normalized = to_transform(reader.info().to_scan).inverse();
    for (Vec3f& p : mesh.vertices) p = Vec3f(to_normalized.apply(Vec3d(p)));
  }
  return mesh;
}

std::vector<SkinTuple> read_skin(const std::filesystem::path& bank, const std::string& id) {
  const store::Bank b = store::Bank::open(bank, store::OpenMode::ReadOnly);
  store::SubjectReader reader = b.open_subject(id);
  std::vector<SkinTuple> skin(reader.info().vertex_count);
  constexpr std::size_t chunk = 1 << 16;
  for (std::size_t first = 0; first < skin.size(); first += chunk)
    reader.read_skin(first, std::span<SkinTuple>(skin).subspan(first, std::min(chunk, skin.size() - first)));
  return skin;
}

}  // namespace skinbank::pipeline

#include "pipeline/bank_contents.h"

namespace skinbank::pipeline {

nlohmann::json subject_json(const store::SubjectInfo& i) {
  const auto& r = i.to_scan.rotation;  // row-major
  const nlohmann::json rotation = {{r[0], r[1], r[2]}, {r[3], r[4], r[5]}, {r[6], r[7], r[8]}};
  nlohmann::json params = nlohmann::json::parse(i.parameters_json.empty() ? "{}" : i.parameters_json, nullptr, false);
  return {{"id", i.id},
          {"source_file", i.source_file},
          {"source_hash", i.source_hash},
          {"vertex_count", i.vertex_count},
          {"triangle_count", i.triangle_count},
          {"mapped_count", i.mapped_count},
          {"covered_count", i.covered_count},
          {"mapped_fraction", i.vertex_count ? double(i.mapped_count) / double(i.vertex_count) : 0.0},
          {"mapped_fraction_of_covered", i.covered_count ? double(i.mapped_count) / double(i.covered_count) : 0.0},
          {"base_loop_levels", i.base_loop_levels},
          {"domain_levels", i.domain_levels},
          {"fit_rms", i.fit_rms},
          {"fit_max", i.fit_max},
          {"to_scan", {{"scale", i.to_scan.scale}, {"rotation", rotation}, {"translation", i.to_scan.translation}}},
          {"parameters", params},
          {"tool_version", i.tool_version},
          {"created_utc", i.created_utc}};
}

std::vector<std::string> list_subjects(const std::filesystem::path& bank) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).list();
}

nlohmann::json subject_json(const std::filesystem::path& bank, const std::string& id) {
  return subject_json(store::Bank::open(bank, store::OpenMode::ReadOnly).info(id));
}

Mesh read_base(const std::filesystem::path& bank, const std::string& id) {
  const store::Bank b = store::Bank::open(bank, store::OpenMode::ReadOnly);
  const store::SubjectReader reader = b.open_subject(id);
  return {reader.base_vertices(), reader.base_faces()};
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

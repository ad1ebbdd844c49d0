#include "pipeline/subject_json.h"

namespace skinbank::pipeline {

nlohmann::json subject_json(const store::SubjectInfo& i) {
  nlohmann::json params = nlohmann::json::parse(i.parameters_json.empty() ? "{}" : i.parameters_json, nullptr, false);
  return {{"id", i.id},
          {"source_file", i.source_file},
          {"source_hash", i.source_hash},
          {"vertices", i.vertex_count},
          {"triangles", i.triangle_count},
          {"mapped", i.mapped_count},
          {"covered", i.covered_count},
          {"mapped_fraction", i.vertex_count ? double(i.mapped_count) / double(i.vertex_count) : 0.0},
          {"mapped_fraction_of_covered", i.covered_count ? double(i.mapped_count) / double(i.covered_count) : 0.0},
          {"base_loop_levels", i.base_loop_levels},
          {"domain_levels", i.domain_levels},
          {"fit_rms", i.fit_rms},
          {"fit_max", i.fit_max},
          {"to_scan", {{"scale", i.to_scan.scale}, {"rotation", i.to_scan.rotation}, {"translation", i.to_scan.translation}}},
          {"parameters", params},
          {"tool_version", i.tool_version},
          {"created_utc", i.created_utc}};
}

}  // namespace skinbank::pipeline

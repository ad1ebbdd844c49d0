#include "pipeline/exaggeration.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <sstream>

#include "core/errors.h"
#include "core/json_text.h"
#include "pipeline/detail/subject_frames.h"
#include "pipeline/option_table.h"
#include "stream/partial_files.h"

namespace skinbank::pipeline {

std::string describe_exaggeration(const ExaggerationOptions& o, const store::Bank& bank) {
  if (o.factor == 0) return {};
  const std::vector<std::string> ids = o.center.empty() ? bank.list() : o.center;
  std::ostringstream s;
  s << std::setprecision(6) << "exaggerated " << o.factor << " against the center face of ";
  for (std::size_t i = 0; i < ids.size(); ++i) s << (i ? "," : "") << ids[i];
  if (!o.weights.empty()) {
    s << "; weights ";
    bool first = true;
    for (const auto& [region, w] : o.weights) {
      s << (first ? "" : ",") << region << "=" << w;
      first = false;
    }
  }
  if (o.regions) s << "; regions " << o.regions->filename().string();
  return s.str();
}

std::map<std::string, double> parse_weights(const std::string& text) {
  std::map<std::string, double> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw OptionError("weights", "'" + item + "' is not region=weight");
    const std::string name = item.substr(0, eq), value = item.substr(eq + 1);
    char* end = nullptr;
    const double w = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || !std::isfinite(w))
      throw OptionError("weights", "'" + value + "' (for " + name + ") is not a number");
    if (!out.emplace(name, w).second) throw OptionError("weights", "region '" + name + "' given twice");
  }
  return out;
}

FaceRegions template_regions(const store::TemplateRecord& tmpl,
                             const std::optional<std::filesystem::path>& file) {
  if (file) {
    FaceRegions r = read_regions_file(*file);
    try {
      validate_face_regions(r, tmpl.mesh.vertices.size());
    } catch (const InvalidInput& e) {
      throw FormatError(file->string(), e.what());
    }
    return r;
  }
  const std::vector<RegionSeed> seeds = default_region_seeds();
  return grow_face_regions(tmpl.mesh, tmpl.landmark_names, tmpl.landmark_vertices, seeds);
}

void write_regions_file(const std::filesystem::path& path, const FaceRegions& regions,
                        const std::string& template_name) {
  nlohmann::ordered_json j;
  j["format"] = "skinbank-regions";
  j["version"] = 1;
  j["template"] = template_name;
  j["template_vertices"] = regions.template_vertices;
  j["falloff"] = regions.falloff;
  j["falloff_unit"] = "template units (geodesic kernel radius)";
  nlohmann::ordered_json r = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < regions.names.size(); ++i) r[regions.names[i]] = regions.members[i];
  j["regions"] = r;
  const std::filesystem::path partial = path.string() + ".partial";
  const stream::PartialFile registration(partial);
  {
    std::ofstream f(partial);
    if (!f) throw FormatError(path.string(), "cannot open for writing");
    f << j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    if (!f.flush()) throw FormatError(path.string(), "write failed");
  }
  std::filesystem::rename(partial, path);
}

FaceRegions read_regions_file(const std::filesystem::path& path) {
  std::ifstream f(path);
  if (!f) throw FormatError(path.string(), "cannot open");
  nlohmann::json j;
  try {
    j = parse_json(std::string(std::istreambuf_iterator<char>(f), {}), path.string());
  } catch (const std::ios_base::failure& e) {
    throw FormatError(path.string(), std::string("read error: ") + e.what());
  }
  try {
    if (j.value("format", "") != "skinbank-regions")
      throw FormatError(path.string(),
                        "not a skinbank regions file (\"format\" is not \"skinbank-regions\")");
    if (j.at("version").get<int>() != 1) throw FormatError(path.string(), "unsupported regions file version");
    FaceRegions r;
    r.template_vertices = j.at("template_vertices").get<std::size_t>();
    r.falloff = j.at("falloff").get<double>();
    for (const auto& [name, members] : j.at("regions").items()) {
      r.names.push_back(name);
      r.members.push_back(members.get<std::vector<std::uint32_t>>());
    }
    validate_face_regions(r, r.template_vertices);
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(path.string(), std::string("bad regions file: ") + e.what());
  } catch (const InvalidInput& e) {
    throw FormatError(path.string(), e.what());
  }
}

Exaggerator::Exaggerator(const store::Bank& bank, const store::TemplateRecord& tmpl,
                         const SubdivisionHierarchy& hierarchy, const ExaggerationOptions& options)
    : options_(options), hierarchy_(hierarchy) {
  const std::map<std::string, double>& weights = options.weights;
  if (!weights.empty() || options.regions) {
    const FaceRegions regions = template_regions(tmpl, options.regions);
    const std::vector<double> w = region_weights(tmpl.mesh, regions, weights);
    // Loop subdivision is linear with stencils summing to 1, so it carries the weights to the base
    // model like positions, keeping the falloff smooth and a constant weight constant.
    std::vector<Vec3f> as_points(w.size());
    for (std::size_t i = 0; i < w.size(); ++i) as_points[i] = {float(w[i]), 0, 0};
    const std::vector<Vec3f> base = hierarchy.to_base(as_points);
    base_weights_.resize(base.size());
    for (std::size_t i = 0; i < base.size(); ++i) base_weights_[i] = base[i].x;
  }
  if (active()) center_ = bank_center_face(bank, options.center);
}

ExaggerationReport Exaggerator::apply(FramedBase& shape, const std::string& what, Progress& progress) const {
  ExaggerationReport r;
  if (!active()) return r;
  r.applied = true;
  const FramedBase original = shape;
  auto at = [&](double f) { return exaggerate(original, center_, f, base_weights_); };
  shape.base = at(options_.factor);
  if (!options_.check) return r;
  r.checked = true;
  r.safe = largest_safe_factor(at, hierarchy_.base_faces(), options_.factor);
  if (!r.safe.requested_ok) {
    std::ostringstream s;
    s << what << ": the base exaggerated by " << options_.factor << " intersects itself (" << r.safe.pairs
      << " triangle pairs";
    if (r.safe.base_pairs) s << " beyond the " << r.safe.base_pairs << " of the unexaggerated base";
    s << "); the largest factor that does not is " << std::setprecision(4) << r.safe.largest_safe;
    progress.warn(s.str());
  }
  return r;
}

}  // namespace skinbank::pipeline

// How automatic correspondence holds when the face moves: ICT-FaceKit identities (one topology, the
// 68 iBUG points as vertex indices) composed with expressions from the model's blend shapes, as
// ../shared/data/ict-facekit/compose.py composes them, each fitted as `skinbank fit` fits a scan.
// Per expression it reports
// - the landmark error (the 51 inner image points, by group, and the named feature points the image
//   points give) against the annotated vertices;
// - the dense correspondence against the same identity's neutral fit: every base vertex of the neutral
//   fit that lies on the neutral scan (within 0.5 mm) is carried by its barycentric place on that
//   scan's triangle to the expression scan, and measured against where the expression's fit put the
//   same base vertex, over the base vertices that lie on both surfaces ("both": their share of the
//   base's vertices; a base vertex the fit left off the scan, as on an open mouth's lips, is not in
//   the mean);
// - the same for the named feature points (the neutral fit's point carried over the skin);
// - the same across neutral identities (identity i's places carried to identity j's scan);
// - what the fit-quality gate did (accepted, refused, with its line).
// Errors in millimetres (the model is in centimetres).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "benchmarks/dense_correspondence.h"
#include "benchmarks/ict_expressions.h"
#include "compute/embree_scene.h"
#include "compute/landmarks/image_landmarks.h"
#include "pipeline/fit.h"
#include "pipeline/progress.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"

using namespace skinbank;
using bench::Expression;

namespace {

constexpr double kMillimetres = 10;  // ICT-FaceKit is in centimetres
constexpr double kOnSurface = 0.05;  // 0.5 mm, in the model's centimetres

std::vector<std::uint32_t> read_ground_truth(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  if (!in) throw std::runtime_error(csv.string() + ": cannot open");
  std::string line;
  std::getline(in, line);
  std::vector<std::uint32_t> v;
  while (std::getline(in, line))
    if (const auto comma = line.find(','); comma != std::string::npos)
      v.push_back(std::uint32_t(std::stoul(line.substr(comma + 1))));
  if (v.size() != 68) throw std::runtime_error(csv.string() + ": expected 68 landmarks");
  return v;
}

struct Group {
  const char* name;
  int first, last;
};
constexpr Group kGroups[] = {{"brows", 17, 26}, {"nose", 27, 35}, {"eyes", 36, 47}, {"mouth", 48, 67}};

struct Run {
  bool accepted = false;
  std::string problem;
  double quality = 0;
  std::array<double, 68> point_error{};  // mm; NaN when missed
  std::map<std::string, double> named_error;
  std::vector<Vec3f> base;
  std::unique_ptr<TriangleScene> scene;
  bench::FittedScan fitted;
  std::vector<double> gate_distance;  // FitCheck::point_distance
  double gate_worst = NAN;
  int gate_point = -1;
  Mesh scan;
  double seconds = 0;
  std::vector<stream::NamedPoint> features;
  double jaw_angle = NAN;   // degrees, as the fit stored it
  double lips_apart = NAN;  // the fit's parameters.mouth.inner_lips_apart (eye-mouth distances)
  bool held_open = false;   // and whether it held the mouth open
  std::uint64_t crossing_pairs = 0;
};

struct Stats {
  double mean = NAN, p95 = NAN, max = NAN;
  std::size_t count = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  s.p95 = v[std::min(v.size() - 1, std::size_t(0.95 * double(v.size())))];
  s.max = v.back();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Landmarks and dense correspondence of ICT-FaceKit identities composed with expressions");
  std::filesystem::path data = SKINBANK_DEFAULT_DATA;
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) data = env;
  app.add_option("--data", data, "Shared data folder");
  std::vector<int> identities{0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  app.add_option("--identities", identities, "ICT-FaceKit identities (0-9)");
  std::vector<std::string> given;
  app.add_option(
      "--expression", given,
      "An expression NAME:SHAPE=W,SHAPE=W,... instead of the default set (neutral is always fitted)");
  int mixes = 0;
  app.add_option("--mixes", mixes,
                 "Random blend-shape mixes as well (others than landmark_accuracy --learn-bias learns from)")
      ->check(CLI::NonNegativeNumber);
  std::filesystem::path json_out, work = std::filesystem::temp_directory_path() / "skinbank-expressions";
  app.add_option("--json", json_out, "Write the figures as JSON");
  app.add_option("--work", work, "Folder for the composed meshes");
  std::filesystem::path heat;
  app.add_option("--heat", heat,
                 "Folder for each expression fit's base (ID_EXPRESSION_base.ply) and its drift against the "
                 "neutral fit per base vertex in mm (ID_EXPRESSION_drift.f32, raw float32, NaN off the "
                 "surfaces: `skinbank render --heat`)");
  bool closed_mouths = false;
  app.add_flag("--closed-mouths", closed_mouths,
               "Fit an open mouth as a closed one (FitJobOptions::open_mouths off), to measure what holding "
               "it open changes");
  CLI11_PARSE(app, argc, argv);

  try {
    std::vector<Expression> expressions = bench::default_expressions();
    if (!given.empty()) {
      expressions = {{"neutral", {}}};
      for (const std::string& g : given) expressions.push_back(bench::parse_expression(g));
    }
    for (const Expression& e : bench::random_expressions(data, 2, mixes)) expressions.push_back(e);
    std::filesystem::create_directories(work);
    const auto truth = read_ground_truth(data / "ict-facekit" / "landmarks_68.csv");
    const store::TemplateRecord tmpl = pipeline::load_template(pipeline::find_template());
    const SubdivisionHierarchy hierarchy(tmpl.mesh, 1, 0);

    // runs[identity][expression]
    std::map<int, std::map<std::string, Run>> runs;
    for (int id : identities) {
      char name[32];
      std::snprintf(name, sizeof name, "identity%03d.obj", id);
      for (const Expression& e : expressions) {
        const std::filesystem::path mesh_path = work / (std::string(name, 11) + "_" + e.name + ".obj");
        bench::write_composed(data / "ict-facekit" / name,
                              bench::compose_positions(data, data / "ict-facekit" / name, e), mesh_path);
        Run& r = runs[id][e.name];  // in place: r.fitted points into it
        r.scan = stream::read_mesh(mesh_path);
        pipeline::FitJobOptions o;
        o.scan = mesh_path;
        o.force = true;  // the gate's verdict is recorded, and the fit measured all the same
        o.open_mouths = !closed_mouths;
        const auto t0 = std::chrono::steady_clock::now();
        pipeline::FitJobResult fit;
        try {
          fit = pipeline::run_fit(tmpl, hierarchy, o, nullptr);
        } catch (const std::exception& ex) {
          std::cerr << mesh_path.filename().string() << ": " << ex.what() << "\n";
          continue;
        }
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        r.accepted = fit.check.passed;
        r.problem = fit.check.problem;
        r.quality = fit.check.quality;
        r.point_error.fill(NAN);
        if (fit.landmarks.image_points.size() == 68)
          for (int k = landmarks::kFirstInner; k < 68; ++k)
            if (fit.landmarks.image_hit[std::size_t(k)])
              r.point_error[std::size_t(k)] =
                  kMillimetres * norm(Vec3d(fit.landmarks.image_points[std::size_t(k)]) -
                                      Vec3d(r.scan.vertices[truth[std::size_t(k)]]));
        for (const landmarks::ImageFeature& f : landmarks::image_features())
          for (const stream::NamedPoint& p : fit.landmarks_used)
            if (p.name == f.name) {
              const Vec3f t = (r.scan.vertices[truth[std::size_t(f.first)]] +
                               r.scan.vertices[truth[std::size_t(f.second)]]) *
                              0.5f;
              r.named_error[p.name] = kMillimetres * norm(Vec3d(p.position) - Vec3d(t));
            }
        r.base = fit.fit.base;
        r.features = fit.landmarks_used;
        if (const auto il = fit.parameters.find("image_landmarks"); il != fit.parameters.end())
          r.jaw_angle = il->value("jaw_angle_degrees", NAN);
        if (const auto m = fit.parameters.find("mouth"); m != fit.parameters.end()) {
          r.lips_apart = m->value("inner_lips_apart", NAN);
          r.held_open = m->value("held_open", false);
        }
        r.crossing_pairs = fit.check.crossing_pairs;
        r.gate_distance = fit.check.point_distance;
        r.gate_worst = fit.check.worst_distance;
        r.gate_point = fit.check.worst_point;
        r.scene =
            std::make_unique<TriangleScene>(r.scan.vertices, r.scan.faces, TriangleScene::Build::Medium);
        r.fitted = bench::fitted_scan(r.scan, *r.scene, r.base, float(kOnSurface));
        double worst_true = 0;
        int worst_true_point = -1;
        for (int k = landmarks::kFirstInner; k < 68; ++k)
          if (r.point_error[std::size_t(k)] > worst_true) {
            worst_true = r.point_error[std::size_t(k)];
            worst_true_point = k;
          }
        std::fprintf(
            stderr,
            "%s %-9s %s quality %.2f %.1f s; jaw %.1f deg; lips apart %.3f%s; worst point %d %.1f mm; gate "
            "worst %d %.3f%s%s\n",
            name, e.name.c_str(), r.accepted ? "accepted" : "REFUSED ", r.quality, r.seconds, r.jaw_angle,
            r.lips_apart, r.held_open ? " (held open)" : "", worst_true_point, worst_true, r.gate_point,
            r.gate_worst, r.problem.empty() ? "" : ": ", r.problem.c_str());
      }
    }

    nlohmann::json out;
    std::map<std::string, std::map<std::string, std::vector<double>>> feature_drift;
    std::printf("%-10s %5s %5s | %6s %6s %6s %6s %6s %6s | %6s %6s | %6s %6s %6s %6s\n", "expression", "acc",
                "ref", "brows", "nose", "eyes", "mouth", "inner", "max", "named", "max", "dense", "p95",
                "max", "both");
    for (const Expression& e : expressions) {
      std::map<std::string, std::vector<double>> group;
      std::vector<double> inner, named, dense_all;
      int accepted = 0, refused = 0;
      double worst_point = 0, worst_named = 0;
      // The dense figures are over the base vertices on both surfaces: how many of the base's those are.
      std::size_t on_both = 0, base_vertices = 0;
      for (int id : identities) {
        const Run& r = runs[id][e.name];
        (r.accepted ? accepted : refused)++;
        if (r.base.empty()) continue;
        for (const Group& g : kGroups)
          for (int k = g.first; k <= g.last; ++k)
            if (!std::isnan(r.point_error[std::size_t(k)])) {
              group[g.name].push_back(r.point_error[std::size_t(k)]);
              inner.push_back(r.point_error[std::size_t(k)]);
              worst_point = std::max(worst_point, r.point_error[std::size_t(k)]);
            }
        for (const auto& [n, err] : r.named_error) {
          named.push_back(err);
          worst_named = std::max(worst_named, err);
        }
        if (e.name != "neutral" && !runs[id]["neutral"].base.empty()) {
          std::vector<double> field =
              bench::correspondence_field(runs[id]["neutral"].fitted, r.fitted, float(kOnSurface));
          for (double& x : field) x *= kMillimetres;
          const std::vector<double> d = bench::measured(field);
          dense_all.insert(dense_all.end(), d.begin(), d.end());
          on_both += d.size();
          base_vertices += field.size();
          if (!heat.empty()) {
            std::filesystem::create_directories(heat);
            char stem[96];
            std::snprintf(stem, sizeof stem, "%03d_%s", id, e.name.c_str());
            Mesh base;
            base.vertices = r.base;
            base.faces.assign(hierarchy.base_faces().begin(), hierarchy.base_faces().end());
            stream::write_mesh(heat / (std::string(stem) + "_base.ply"), base);
            const std::vector<float> heat_field(field.begin(), field.end());
            std::ofstream f(heat / (std::string(stem) + "_drift.f32"), std::ios::binary);
            f.write(reinterpret_cast<const char*>(heat_field.data()),
                    std::streamsize(heat_field.size() * sizeof(float)));
            if (!f) throw std::runtime_error((heat / stem).string() + "_drift.f32: cannot write");
          }
          // The same for the named feature points: where the neutral fit's point lies on the skin, carried
          // to the expression scan, against the expression's point.
          const Run& n = runs[id]["neutral"];
          for (std::size_t k = 0; k < r.features.size() && k < n.features.size(); ++k) {
            const bench::SurfacePlace p =
                bench::locate(*n.scene, n.scan, n.features[k].position, float(kOnSurface));
            if (p.found)
              feature_drift[e.name][r.features[k].name].push_back(
                  kMillimetres * norm(bench::position(r.scan, p) - Vec3d(r.features[k].position)));
          }
          const Stats s = stats(d);
          out["runs"][e.name][std::to_string(id)]["dense"] = {{"mean", s.mean},
                                                              {"p95", s.p95},
                                                              {"max", s.max},
                                                              {"on_both", s.count},
                                                              {"base_vertices", field.size()}};
        }
        auto& j = out["runs"][e.name][std::to_string(id)];
        j["accepted"] = r.accepted;
        j["problem"] = r.problem;
        j["quality"] = r.quality;
        j["seconds"] = r.seconds;
        j["jaw_angle_degrees"] = r.jaw_angle;
        j["inner_lips_apart"] = r.lips_apart;
        j["held_open"] = r.held_open;
        j["crossing_pairs"] = r.crossing_pairs;
        j["gate_worst"] = r.gate_worst;
        j["gate_point"] = r.gate_point;
        j["gate_distance"] = r.gate_distance;
        j["point_error"] = std::vector<double>(r.point_error.begin(), r.point_error.end());
        std::vector<double> own;
        for (int k = landmarks::kFirstInner; k < 68; ++k)
          if (!std::isnan(r.point_error[std::size_t(k)])) own.push_back(r.point_error[std::size_t(k)]);
        j["inner_mean"] = stats(own).mean;
      }
      std::vector<double> per_point(68, NAN);
      for (int k = landmarks::kFirstInner; k < 68; ++k) {
        std::vector<double> v;
        for (int id : identities)
          if (!std::isnan(runs[id][e.name].point_error[std::size_t(k)]))
            v.push_back(runs[id][e.name].point_error[std::size_t(k)]);
        per_point[std::size_t(k)] = stats(v).mean;
      }
      out["per_point"][e.name] = per_point;
      const Stats si = stats(inner), sn = stats(named), sd = stats(dense_all);
      auto mean_of = [&](const char* g) { return stats(group[g]).mean; };
      const double both = base_vertices ? double(on_both) / double(base_vertices) : NAN;
      std::printf(
          "%-10s %5d %5d | %6.2f %6.2f %6.2f %6.2f %6.2f %6.1f | %6.2f %6.1f | %6.2f %6.2f %6.1f %5.1f%%\n",
          e.name.c_str(), accepted, refused, mean_of("brows"), mean_of("nose"), mean_of("eyes"),
          mean_of("mouth"), si.mean, worst_point, sn.mean, worst_named, sd.mean, sd.p95, sd.max, 100 * both);
      out["table"][e.name] = {
          {"accepted", accepted},     {"refused", refused},       {"brows", mean_of("brows")},
          {"nose", mean_of("nose")},  {"eyes", mean_of("eyes")},  {"mouth", mean_of("mouth")},
          {"inner_mean", si.mean},    {"inner_max", worst_point}, {"named_mean", sn.mean},
          {"named_max", worst_named}, {"dense_mean", sd.mean},    {"dense_p95", sd.p95},
          {"dense_on_both", both}};
    }
    // The named points that moved most over the skin, per expression (all of them in the JSON).
    for (const auto& [expression, by_name] : feature_drift) {
      std::vector<std::pair<double, std::string>> v;
      for (const auto& [name, d] : by_name) v.push_back({stats(d).mean, name});
      std::sort(v.rbegin(), v.rend());
      std::printf("named points' drift, %s:", expression.c_str());
      for (std::size_t i = 0; i < std::min<std::size_t>(v.size(), 6); ++i)
        std::printf(" %s %.1f", v[i].second.c_str(), v[i].first);
      std::printf(" mm\n");
      for (const auto& [x, name] : v) out["feature_drift"][expression][name] = x;
    }
    // Across neutral identities: each ordered pair.
    std::vector<double> across;
    for (int i : identities)
      for (int j : identities) {
        if (i == j) continue;
        const Run &a = runs[i]["neutral"], &b = runs[j]["neutral"];
        if (a.base.empty() || b.base.empty()) continue;
        std::vector<double> d = bench::correspondence_distances(a.fitted, b.fitted, float(kOnSurface));
        for (double& x : d) x *= kMillimetres;
        const Stats s = stats(std::move(d));
        if (s.count) across.push_back(s.mean);
      }
    const Stats sa = stats(across);
    std::printf("across neutral identities: mean of pair means %.2f mm (max %.2f, %zu pairs)\n", sa.mean,
                sa.max, sa.count);
    out["across_neutral"] = {{"mean", sa.mean}, {"max_pair", sa.max}, {"pairs", sa.count}};
    if (!json_out.empty()) std::ofstream(json_out) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "expression_correspondence: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

// How close the image landmarks come to annotated ones, and how long finding them takes: each
// ICT-FaceKit identity (centimetres, with the 68 Multi-PIE points as vertex indices) is searched with
// no hints, and the 51 inner points found are compared with the annotated vertices, by group. Prints
// a table (and --json), errors in millimetres.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <future>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "benchmarks/bias_learning.h"
#include "benchmarks/ict_expressions.h"
#include "compute/landmarks/image_landmarks.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"

using namespace skinbank;

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<std::uint32_t> read_ground_truth(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  if (!in) throw std::runtime_error(csv.string() + ": cannot open");
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::uint32_t> v;
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    v.push_back(std::uint32_t(std::stoul(line.substr(comma + 1))));
  }
  if (v.size() != 68) throw std::runtime_error(csv.string() + ": expected 68 landmarks");
  return v;
}

struct Group {
  const char* name;
  int first, last;  // inclusive
};
constexpr Group kGroups[] = {{"brows", 17, 26}, {"nose", 27, 35}, {"eyes", 36, 47}, {"mouth", 48, 67}};

struct LearningFace {
  int identity;
  std::string expression;
  std::array<Vec3f, 68> truth{};  //!< the annotated vertices' positions
  landmarks::ImageLandmarks raw;  //!< found without the correction
  bench::BiasSample sample;
};

nlohmann::json vectors_json(std::span<const Vec3f> v) {
  nlohmann::json j = nlohmann::json::array();
  for (const Vec3f& p : v) j.push_back({p.x, p.y, p.z});
  return j;
}
Vec3f vector_from(const nlohmann::json& j) {
  return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

// The faces found, so that the correction can be learned again with other settings without finding them
// again.
void save_faces(const std::vector<LearningFace>& faces, const std::filesystem::path& path) {
  nlohmann::json out = nlohmann::json::array();
  for (const LearningFace& x : faces)
    out.push_back({{"identity", x.identity},
                   {"expression", x.expression},
                   {"truth", vectors_json(x.truth)},
                   {"points", vectors_json(x.raw.points)},
                   {"hit", std::vector<int>(x.raw.hit.begin(), x.raw.hit.end())},
                   {"front", vectors_json(std::span(&x.raw.front, 1))[0]},
                   {"up", vectors_json(std::span(&x.raw.up, 1))[0]}});
  std::ofstream(path) << out.dump() << "\n";
}

std::vector<LearningFace> load_faces(const std::filesystem::path& path) {
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  std::vector<LearningFace> faces;
  for (const nlohmann::json& f : j) {
    LearningFace x;
    x.identity = f["identity"].get<int>();
    x.expression = f["expression"].get<std::string>();
    for (int i = 0; i < 68; ++i) {
      x.truth[std::size_t(i)] = vector_from(f["truth"][std::size_t(i)]);
      x.raw.points[std::size_t(i)] = vector_from(f["points"][std::size_t(i)]);
      x.raw.hit[std::size_t(i)] = std::uint8_t(f["hit"][std::size_t(i)].get<int>());
    }
    x.raw.front = vector_from(f["front"]);
    x.raw.up = vector_from(f["up"]);
    x.raw.found = true;
    faces.push_back(std::move(x));
  }
  return faces;
}

void describe_sample(LearningFace& x) {
  const landmarks::FaceFrame frame = landmarks::face_frame(x.raw);
  x.sample.shape = landmarks::shape_descriptor(x.raw.points, frame);
  for (int i = landmarks::kFirstInner; i < 68; ++i)
    x.sample.target[std::size_t(i)] = frame.to_face(x.truth[std::size_t(i)] - x.raw.points[std::size_t(i)]);
}

template <class Keep>
std::vector<const bench::BiasSample*> training_set(const std::vector<LearningFace>& faces, Keep keep) {
  std::vector<const bench::BiasSample*> out;
  for (const LearningFace& x : faces)
    if (keep(x)) out.push_back(&x.sample);
  return out;
}

// Mean and largest error (mm) of each face's 51 inner points corrected by `model_for(face)`, summed
// per expression ("mix" for every random mix) and in all.
template <class ModelFor>
void print_corrected(const char* title, const std::vector<LearningFace>& faces, ModelFor model_for,
                     double unit_mm) {
  std::map<std::string, std::array<double, 3>> by;  // sum, count, max
  for (const LearningFace& x : faces) {
    const std::array<Vec3f, 68> b = model_for(x).apply(x.sample.shape);
    const landmarks::FaceFrame frame = landmarks::face_frame(x.raw);
    const std::string key = x.expression.rfind("mix", 0) == 0 ? "mixes" : x.expression;
    for (const std::string& k : {key, std::string("all")})
      for (int i = landmarks::kFirstInner; i < 68; ++i) {
        const Vec3f q = x.truth[std::size_t(i)];
        const double e =
            x.raw.hit[std::size_t(i)]
                ? norm(Vec3d(x.raw.points[std::size_t(i)] + frame.to_scan(b[std::size_t(i)]) - q)) * unit_mm
                : INFINITY;
        auto& v = by[k];
        v[0] += e, v[1] += 1, v[2] = std::max(v[2], e);
      }
  }
  std::printf("%s\n", title);
  for (const auto& [k, v] : by)
    std::printf("  %-9s mean %.2f mm, max %.2f mm\n", k.c_str(), v[0] / v[1], v[2]);
}

// The correction's errors: uncorrected; a mean alone and the shape-dependent model, each learned
// without the face's identity (leave-one-identity-out); and the model learned without the face's
// expression (leave-one-expression-out, every random mix counted as its own expression).
void report_bias_learning(const std::vector<LearningFace>& faces, int modes, double ridge, double unit_mm) {
  bench::BiasModel none =
      bench::learn_bias(training_set(faces, [](const LearningFace&) { return true; }), 0, 0);
  none.coefficients.setZero();
  print_corrected(
      "without the correction", faces, [&](const LearningFace&) -> const bench::BiasModel& { return none; },
      unit_mm);
  std::map<int, bench::BiasModel> mean_without, model_without;
  for (int id = 0; id < 10; ++id) {
    const auto others = training_set(faces, [id](const LearningFace& x) { return x.identity != id; });
    mean_without[id] = bench::learn_bias(others, 0, ridge);
    model_without[id] = bench::learn_bias(others, modes, ridge);
  }
  print_corrected(
      "a mean correction, leave-one-identity-out", faces,
      [&](const LearningFace& x) -> const bench::BiasModel& { return mean_without[x.identity]; }, unit_mm);
  char title[160];
  std::snprintf(title, sizeof title, "%d shape modes (ridge %.3g), leave-one-identity-out", modes, ridge);
  print_corrected(
      title, faces,
      [&](const LearningFace& x) -> const bench::BiasModel& { return model_without[x.identity]; }, unit_mm);
  std::map<std::string, bench::BiasModel> without_expression;
  for (const LearningFace& x : faces)
    if (!without_expression.count(x.expression))
      without_expression[x.expression] = bench::learn_bias(
          training_set(faces, [&](const LearningFace& y) { return y.expression != x.expression; }), modes,
          ridge);
  std::snprintf(title, sizeof title, "%d shape modes, leave-one-expression-out", modes);
  print_corrected(
      title, faces,
      [&](const LearningFace& x) -> const bench::BiasModel& { return without_expression[x.expression]; },
      unit_mm);
  // A face of an identity and an expression that were both left out, as a new person's new face is.
  std::map<std::pair<int, std::string>, bench::BiasModel> without_both;
  for (const LearningFace& x : faces)
    without_both[{x.identity, x.expression}] = bench::learn_bias(
        training_set(
            faces,
            [&](const LearningFace& y) { return y.expression != x.expression && y.identity != x.identity; }),
        modes, ridge);
  std::snprintf(title, sizeof title, "%d shape modes, leave-one-identity-and-expression-out", modes);
  print_corrected(
      title, faces,
      [&](const LearningFace& x) -> const bench::BiasModel& {
        return without_both[{x.identity, x.expression}];
      },
      unit_mm);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Image-landmark accuracy on the ICT-FaceKit identities");
  std::filesystem::path data = SKINBANK_DEFAULT_DATA;
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) data = env;
  std::filesystem::path json_out;
  double unit_mm = 10;  // ICT-FaceKit is in centimetres
  app.add_option("--data", data, "Shared data folder");
  app.add_option("--json", json_out, "Write the figures as JSON");
  std::filesystem::path dump;
  app.add_option("--dump", dump, "Write each identity's found and annotated points as CSV into this folder");
  int only = -1;
  app.add_option("--identity", only, "Only this identity (0-9)");
  std::vector<std::filesystem::path> scans;
  app.add_option("--scan", scans,
                 "Instead of the accuracy table: time the image landmarks of these meshes (no hints), "
                 "the template's reference included")
      ->check(CLI::ExistingFile);
  std::filesystem::path learn_bias;
  app.add_option(
      "--learn-bias", learn_bias,
      "Instead of the accuracy table: learn the detector's bias (detector_bias()) from the ten "
      "identities found without it, write it as the C++ rows of compute/landmarks/detector_bias.inc, "
      "and print the errors with it, each identity corrected by the bias of the nine others");
  bool with_expressions = false;
  app.add_flag("--with-expressions", with_expressions,
               "With --learn-bias: learn from each identity composed with the expressions of "
               "expression_correspondence as well as neutral");
  int mixes = 8, bias_modes = 8;
  std::filesystem::path faces_file;
  app.add_option("--faces", faces_file,
                 "With --learn-bias: keep the faces found in this JSON file, and read them from it when it "
                 "exists (to learn again with other --modes or --ridge)");
  double bias_ridge = 0.05;
  app.add_option("--mixes", mixes, "With --with-expressions: random blend-shape mixes per identity as well")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--modes", bias_modes, "With --learn-bias: shape modes the correction depends on")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--ridge", bias_ridge, "With --learn-bias: ridge weight on the modes' terms")
      ->check(CLI::NonNegativeNumber);
  std::vector<std::filesystem::path> matrix;
  app.add_option("--orientations", matrix,
                 "Instead of the accuracy table: find the landmarks of each mesh as stored, then turned into "
                 "the 24 axis-aligned frames and 10 random rotations, each scaled by 0.001, 0.1 or 10 in "
                 "turn and moved, and report how far the 51 inner points move after undoing the transform")
      ->check(CLI::ExistingFile);
  int repeat = 3;
  app.add_option("--repeat", repeat, "With --scan: runs per mesh (the fastest is reported)")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);

  try {
    const auto t0 = std::chrono::steady_clock::now();
    const landmarks::FaceDetector detector;
    const double load_s = seconds_since(t0);
    Mesh tmesh = stream::read_mesh(data / "canonical_face_model.obj");
    std::vector<std::string> names;
    std::vector<std::uint32_t> vertices;
    for (const stream::NamedVertex& v :
         stream::read_template_landmarks(data / "canonical_face_landmarks.csv")) {
      names.push_back(v.name);
      vertices.push_back(v.vertex);
    }
    const auto t_ref = std::chrono::steady_clock::now();
    const auto reference = landmarks::template_reference(tmesh, names, vertices, detector);
    const double reference_s = seconds_since(t_ref);
    if (!matrix.empty()) {
      std::vector<std::array<std::array<double, 3>, 3>> turns;
      for (int a = 0; a < 3; ++a)  // the 24 axis frames: signed permutation matrices of determinant 1
        for (int b = 0; b < 3; ++b)
          for (int c = 0; c < 3; ++c) {
            if (a == b || b == c || a == c) continue;
            for (int sign = 0; sign < 8; ++sign) {
              std::array<std::array<double, 3>, 3> r{};
              r[0][std::size_t(a)] = sign & 1 ? -1 : 1;
              r[1][std::size_t(b)] = sign & 2 ? -1 : 1;
              r[2][std::size_t(c)] = sign & 4 ? -1 : 1;
              const double det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
                                 r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                                 r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
              if (det > 0) turns.push_back(r);
            }
          }
      std::mt19937_64 random(20261218);
      std::normal_distribution<double> normal;
      for (int k = 0; k < 10; ++k) {  // uniform random rotations, from unit quaternions
        double w = normal(random), x = normal(random), y = normal(random), z = normal(random);
        const double n = std::sqrt(w * w + x * x + y * y + z * z);
        w /= n, x /= n, y /= n, z /= n;
        turns.push_back({{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}});
      }
      const double scales[] = {0.001, 0.1, 10};
      std::printf("%-16s %5s %6s %7s %8s %8s %10s\n", "mesh", "runs", "found", "framed", "max", "p99",
                  "over 1 %%");
      int all_runs = 0, all_found = 0, all_over = 0;
      double all_max = 0;
      for (const std::filesystem::path& path : matrix) {
        const Mesh m = stream::read_mesh(path);
        Box3f box;
        for (const Vec3f& v : m.vertices) box.add(v);
        const double diag = box.diagonal();
        const landmarks::ImageLandmarks plain =
            landmarks::find_image_landmarks(m.vertices, m.faces, detector, &reference);
        if (!plain.found) {
          std::printf("%-16s not found as stored\n", path.filename().string().c_str());
          continue;
        }
        // Deviations relative to the face's eye-mouth distance, reported in millimetres of a face of
        // 70 mm from eyes to mouth (so meshes in any unit compare).
        const double unit = landmarks::eye_mouth_distance(plain.points);
        std::vector<double> dev;
        int runs = 0, found_n = 0, over = 0, framed = 0;
        for (std::size_t k = 0; k < turns.size(); ++k) {
          const auto& r = turns[k];
          const double scale = scales[k % 3];
          const Vec3d move{diag * scale * (3.0 + double(k)), -diag * scale * 2.0, diag * scale * 5.0};
          Mesh t = m;
          for (Vec3f& v : t.vertices) {
            const Vec3d p(v);
            v = Vec3f(Vec3d{r[0][0] * p.x + r[0][1] * p.y + r[0][2] * p.z,
                            r[1][0] * p.x + r[1][1] * p.y + r[1][2] * p.z,
                            r[2][0] * p.x + r[2][1] * p.y + r[2][2] * p.z} *
                          scale +
                      move);
          }
          landmarks::ImageLandmarks f;
          ++runs;
          try {
            f = landmarks::find_image_landmarks(t.vertices, t.faces, detector, &reference);
          } catch (const std::exception& e) {
            std::printf("  %s, pose %zu: %s\n", path.filename().string().c_str(), k, e.what());
            continue;
          }
          if (!f.found) {
            std::printf("  %s, pose %zu: no face found (search score %.2f, %d views)\n",
                        path.filename().string().c_str(), k, f.search_score, f.views);
            continue;
          }
          ++found_n;
          framed += f.surface_framed;  // the last close-up framed by the template's surface
          double worst = 0;
          int worst_i = -1;
          for (int i = landmarks::kFirstInner; i < 68; ++i) {
            const Vec3d q = (Vec3d(f.points[std::size_t(i)]) - move) / scale;  // undo: R^T (q - move) / s
            const Vec3d back{r[0][0] * q.x + r[1][0] * q.y + r[2][0] * q.z,
                             r[0][1] * q.x + r[1][1] * q.y + r[2][1] * q.z,
                             r[0][2] * q.x + r[1][2] * q.y + r[2][2] * q.z};
            const double d = norm(back - Vec3d(plain.points[std::size_t(i)])) / unit * 70.0;
            dev.push_back(d);
            if (d > worst) worst = d, worst_i = i;
          }
          if (worst > 1.0) {
            ++over;
            std::printf("  %s, pose %zu (scale %g): point %d moved by %.2f mm (scores %.2f / %.2f)\n",
                        path.filename().string().c_str(), k, scale, worst_i, worst, f.search_score, f.score);
          }
        }
        std::sort(dev.begin(), dev.end());
        const double mx = dev.empty() ? 0 : dev.back(), p99 = dev.empty() ? 0 : dev[dev.size() * 99 / 100];
        std::printf("%-16s %5d %6d %7d %8.3f %8.3f %10.1f\n", path.filename().string().c_str(), runs, found_n,
                    framed, mx, p99, 100.0 * over / std::max(1, found_n));
        std::fflush(stdout);
        all_runs += runs;
        all_found += found_n;
        all_over += over;
        all_max = std::max(all_max, mx);
      }
      std::printf(
          "all: %d runs, %d found, %d with a point moved over 1 mm (of a face of 70 mm eyes to mouth), "
          "largest move %.3f mm\n",
          all_runs, all_found, all_over, all_max);
      return 0;
    }
    if (!scans.empty()) {
      // As `add` finds them: the template's reference on a thread while the scan's orientation is
      // searched. Warm: the shape model already loaded (add loads it while it reads the scan); cold:
      // a detector made at the start, its model read in the background meanwhile.
      std::printf("model load %.2f s, template reference alone %.2f s\n", load_s, reference_s);
      std::printf("%-24s %8s %8s %8s %6s %6s %6s %8s %6s\n", "scan", "warm s", "search s", "cold s", "views",
                  "passes", "score", "surface", "met");
      auto run = [&](const Mesh& m, const landmarks::FaceDetector& d) {
        std::future<landmarks::TemplateReference> pending = std::async(
            std::launch::async, [&] { return landmarks::template_reference(tmesh, names, vertices, d); });
        std::optional<landmarks::TemplateReference> r;
        auto found = landmarks::find_image_landmarks(m.vertices, m.faces, d, [&] {
          r = pending.get();
          return &*r;
        });
        if (pending.valid()) pending.wait();
        return found;
      };
      for (const std::filesystem::path& scan : scans) {
        const Mesh m = stream::read_mesh(scan);
        double warm = INFINITY, search = 0, cold = INFINITY;
        landmarks::ImageLandmarks found;
        for (int k = 0; k < repeat; ++k) {
          const auto t1 = std::chrono::steady_clock::now();
          found = run(m, detector);
          if (const double s = seconds_since(t1); s < warm) {
            warm = s;
            search = found.search_seconds;
          }
          const auto t2 = std::chrono::steady_clock::now();
          const landmarks::FaceDetector fresh(landmarks::default_shape_model(),
                                              landmarks::FaceDetector::Loading::Background);
          run(m, fresh);
          cold = std::min(cold, seconds_since(t2));
        }
        std::printf("%-24s %8.3f %8.3f %8.3f %6d %6d %6.2f %8.4f %6.2f\n", scan.filename().string().c_str(),
                    warm, search, cold, found.views, found.refinements, found.score, found.surface_distance,
                    found.surface_met);
      }
      return 0;
    }
    const auto truth = read_ground_truth(data / "ict-facekit/landmarks_68.csv");
    if (!learn_bias.empty()) {
      landmarks::ImageLandmarkOptions o;
      o.correct_bias = false;
      o.reread_mouth_corners = false;  // the table is learned from the detector's own points
      std::vector<bench::Expression> expressions{{"neutral", {}}};
      if (with_expressions) {
        expressions = bench::default_expressions();
        for (const bench::Expression& e : bench::random_expressions(data, 1, mixes)) expressions.push_back(e);
      }
      std::vector<LearningFace> faces;
      const bool saved = !faces_file.empty() && std::filesystem::exists(faces_file);
      if (saved) faces = load_faces(faces_file);
      for (int id = 0; !saved && id < 10; ++id) {
        char name[32];
        std::snprintf(name, sizeof name, "identity%03d.obj", id);
        Mesh mesh = stream::read_mesh(data / "ict-facekit" / name);
        for (const bench::Expression& e : expressions) {
          LearningFace x{id, e.name, {}, {}, {}};
          const std::vector<Vec3d> moved = bench::compose_positions(data, data / "ict-facekit" / name, e);
          if (moved.size() != mesh.vertices.size())
            throw std::runtime_error(std::string(name) + ": vertex count");
          for (std::size_t i = 0; i < moved.size(); ++i) mesh.vertices[i] = Vec3f(moved[i]);
          x.raw = landmarks::find_image_landmarks(mesh.vertices, mesh.faces, detector, &reference, o);
          if (!x.raw.found) throw std::runtime_error(std::string(name) + " " + e.name + ": no face found");
          for (int i = 0; i < 68; ++i) x.truth[std::size_t(i)] = mesh.vertices[truth[std::size_t(i)]];
          faces.push_back(std::move(x));
          std::fprintf(stderr, "\r%zu faces found", faces.size());
        }
      }
      std::fprintf(stderr, "\n");
      if (!faces_file.empty() && !saved) save_faces(faces, faces_file);
      for (LearningFace& x : faces) describe_sample(x);
      report_bias_learning(faces, bias_modes, bias_ridge, unit_mm);
      const bench::BiasModel model = bench::learn_bias(
          training_set(faces, [](const LearningFace&) { return true; }), bias_modes, bias_ridge);
      std::ofstream out(learn_bias);
      bench::write_bias_table(model, out);
      if (!out) throw std::runtime_error(learn_bias.string() + ": cannot write");
      return 0;
    }
    std::printf("model load %.2f s\n", load_s);
    std::printf("%-12s %6s %6s %5s %8s %8s %8s %8s %8s %8s\n", "identity", "score", "sec", "views", "brows",
                "nose", "eyes", "mouth", "mean", "max");
    nlohmann::json report = nlohmann::json::array();
    double all_sum = 0, all_max = 0;
    int all_n = 0;
    for (int id = 0; id < 10; ++id) {
      if (only >= 0 && id != only) continue;
      char name[32];
      std::snprintf(name, sizeof name, "identity%03d.obj", id);
      Mesh m = stream::read_mesh(data / "ict-facekit" / name);
      const auto t1 = std::chrono::steady_clock::now();
      const landmarks::ImageLandmarks found =
          landmarks::find_image_landmarks(m.vertices, m.faces, detector, &reference);
      const double s = seconds_since(t1);
      nlohmann::json row = {{"identity", name},
                            {"found", found.found},
                            {"score", found.score},
                            {"seconds", s},
                            {"views", found.views}};
      std::printf("%-12s %4.2f/%4.2f %6.2f %5d", name, found.search_score, found.score, s, found.views);
      if (!dump.empty()) {
        std::ofstream f(dump / (std::string(name) + ".found.csv")),
            t(dump / (std::string(name) + ".truth.csv"));
        f << "name,x,y,z\n";
        t << "name,x,y,z\n";
        for (int i = 0; i < 68; ++i) {
          const Vec3f p = found.points[std::size_t(i)], q = m.vertices[truth[std::size_t(i)]];
          f << "f" << i << ',' << p.x << ',' << p.y << ',' << p.z << '\n';
          t << "t" << i << ',' << q.x << ',' << q.y << ',' << q.z << '\n';
        }
      }
      double sum = 0, mx = 0;
      int n = 0;
      for (const Group& g : kGroups) {
        double gsum = 0, gmax = 0;
        int gn = 0;
        for (int i = g.first; i <= g.last; ++i) {
          const double e =
              found.found && found.hit[std::size_t(i)]
                  ? norm(Vec3d(found.points[std::size_t(i)]) - Vec3d(m.vertices[truth[std::size_t(i)]])) *
                        unit_mm
                  : INFINITY;
          gsum += e;
          gmax = std::max(gmax, e);
          ++gn;
        }
        row[g.name] = {{"mean_mm", gsum / gn}, {"max_mm", gmax}};
        std::printf(" %4.2f/%-4.1f", gsum / gn, gmax);
        sum += gsum;
        mx = std::max(mx, gmax);
        n += gn;
      }
      row["mean_mm"] = sum / n;
      row["max_mm"] = mx;
      std::printf(" %8.2f %8.2f\n", sum / n, mx);
      report.push_back(row);
      all_sum += sum;
      all_n += n;
      all_max = std::max(all_max, mx);
    }
    std::printf("all inner points: mean %.2f mm, max %.2f mm\n", all_sum / all_n, all_max);
    if (!json_out.empty()) {
      std::ofstream(json_out) << nlohmann::json{
          {"identities", report},
          {"mean_mm", all_sum / all_n},
          {"max_mm", all_max},
          {"model_load_seconds",
           load_s}}.dump(2);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "landmark_accuracy: %s\n", e.what());
    return 1;
  }
  return 0;
}

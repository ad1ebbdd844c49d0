// How close the image landmarks come to annotated ones, and how long finding them takes: each
// ICT-FaceKit identity (centimetres, with the 68 Multi-PIE points as vertex indices) is searched with
// no hints, and the 51 inner points found are compared with the annotated vertices, by group. Prints
// a table (and --json), errors in millimetres.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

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
    const auto reference = landmarks::template_reference(tmesh, names, vertices, detector);
    const auto truth = read_ground_truth(data / "ict-facekit/landmarks_68.csv");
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

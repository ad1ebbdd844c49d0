#pragma once
// ICT-FaceKit identities with expressions, composed as ../shared/data/ict-facekit/compose.py composes
// them: every vertex moved by the weighted (shape - neutral) deltas of the model's blend shapes, faces
// kept, so the identity's 68 annotated vertices stay the ground truth. Used by landmark_accuracy (the
// detector's bias learned over identities and expressions) and expression_correspondence.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/types.h"

namespace skinbank::bench {

struct Expression {
  std::string name;
  std::vector<std::pair<std::string, double>> mix;  //!< blend shape name, weight
};

//! The expressions measured by default: neutral first, then the capture session's usual ones (an open
//! jaw, a smile, surprise, a pucker, closed eyes, and a mixed mid-speech face).
inline std::vector<Expression> default_expressions() {
  return {
      {"neutral", {}},
      {"jaw_open", {{"jawOpen", 1}}},
      {"smile", {{"mouthSmile_L", 1}, {"mouthSmile_R", 1}, {"cheekSquint_L", 0.4}, {"cheekSquint_R", 0.4}}},
      {"surprise",
       {{"browInnerUp_L", 1},
        {"browInnerUp_R", 1},
        {"browOuterUp_L", 1},
        {"browOuterUp_R", 1},
        {"eyeWide_L", 1},
        {"eyeWide_R", 1},
        {"jawOpen", 0.6}}},
      {"pucker", {{"mouthPucker", 1}, {"mouthFunnel", 0.3}}},
      {"blink", {{"eyeBlink_L", 1}, {"eyeBlink_R", 1}}},
      {"talk", {{"jawOpen", 0.45}, {"mouthStretch_L", 0.4}, {"mouthStretch_R", 0.4}, {"browDown_L", 0.5}}},
  };
}

//! `count` mixes of the model's blend shapes, the same for the same seed: each of two to four shapes
//! (the gaze and pupil shapes left out: they move no skin a landmark is on), weights 0.3 to 1, named
//! "mixSEED_K". The shapes are those in ../shared/data/ict-facekit/expressions.
inline std::vector<Expression> random_expressions(const std::filesystem::path& data, std::uint32_t seed,
                                                  int count) {
  std::vector<std::string> shapes;
  for (const auto& entry : std::filesystem::directory_iterator(data / "ict-facekit" / "expressions")) {
    const std::string name = entry.path().stem().string();
    if (entry.path().extension() != ".obj" || name == "generic_neutral_mesh" ||
        name.rfind("eyeLook", 0) == 0 || name.rfind("Pupil", 0) == 0)
      continue;
    shapes.push_back(name);
  }
  std::sort(shapes.begin(), shapes.end());
  if (shapes.size() < 4) throw std::runtime_error("ict-facekit/expressions: fewer than 4 blend shapes");
  std::mt19937 random(seed);  // its sequence is fixed by the standard; the arithmetic below is ours
  std::vector<Expression> out;
  for (int k = 0; k < count; ++k) {
    Expression e;
    e.name = "mix" + std::to_string(seed) + "_" + std::to_string(k);
    const int n = 2 + int(random() % 3);
    while (int(e.mix.size()) < n) {
      const std::string& shape = shapes[random() % shapes.size()];
      if (std::any_of(e.mix.begin(), e.mix.end(), [&](const auto& m) { return m.first == shape; })) continue;
      e.mix.emplace_back(shape, 0.3 + 0.7 * double(random()) / double(std::mt19937::max()));
    }
    out.push_back(std::move(e));
  }
  return out;
}

//! "NAME:SHAPE=W,SHAPE=W,...". \throw std::runtime_error on another form.
inline Expression parse_expression(const std::string& text) {
  Expression e;
  const auto colon = text.find(':');
  if (colon == std::string::npos) throw std::runtime_error("expression '" + text + "': NAME:SHAPE=W,...");
  e.name = text.substr(0, colon);
  std::istringstream s(text.substr(colon + 1));
  std::string item;
  while (std::getline(s, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw std::runtime_error("expression '" + text + "': SHAPE=W");
    e.mix.emplace_back(item.substr(0, eq), std::stod(item.substr(eq + 1)));
  }
  return e;
}

//! The positions (`v` lines) of an OBJ file, in file order.
inline std::vector<Vec3d> obj_positions(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::vector<Vec3d> v;
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("v ", 0) == 0) {
      std::istringstream s(line.substr(2));
      Vec3d p{};
      s >> p.x >> p.y >> p.z;
      v.push_back(p);
    }
  return v;
}

//! The identity's positions moved by the expression's deltas (compose.py's arithmetic).
//! \throw std::runtime_error when a shape's vertex count differs.
inline std::vector<Vec3d> compose_positions(const std::filesystem::path& data,
                                            const std::filesystem::path& identity, const Expression& e) {
  const std::filesystem::path shapes = data / "ict-facekit" / "expressions";
  std::vector<Vec3d> v = obj_positions(identity);
  if (e.mix.empty()) return v;
  const std::vector<Vec3d> neutral = obj_positions(shapes / "generic_neutral_mesh.obj");
  for (const auto& [name, w] : e.mix) {
    const std::vector<Vec3d> shape = obj_positions(shapes / (name + ".obj"));
    if (shape.size() != v.size() || neutral.size() != v.size())
      throw std::runtime_error(name + ": vertex count differs from the identity's");
    for (std::size_t i = 0; i < v.size(); ++i) v[i] += (shape[i] - neutral[i]) * w;
  }
  return v;
}

//! Writes the composed identity as compose.py does: its `v` lines, and the identity's faces with
//! vertex indices only. \throw std::runtime_error when a file cannot be read or written.
inline void write_composed(const std::filesystem::path& identity, const std::vector<Vec3d>& positions,
                           const std::filesystem::path& out) {
  std::ifstream in(identity);
  std::ofstream o(out);
  char text[96];
  for (const Vec3d& p : positions) {
    std::snprintf(text, sizeof text, "v %.6f %.6f %.6f\n", p.x, p.y, p.z);
    o << text;
  }
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("f ", 0) != 0) continue;
    std::istringstream s(line.substr(2));
    std::string corner;
    o << 'f';
    while (s >> corner) o << ' ' << corner.substr(0, corner.find('/'));
    o << '\n';
  }
  if (!in.eof() || !o) throw std::runtime_error(out.string() + ": cannot write the composed mesh");
}

}  // namespace skinbank::bench

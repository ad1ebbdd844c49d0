#pragma once
// The bank the structure-aware bank harnesses start from, written with the bank writer: a small
// synthetic template (a 6x6 grid, 50 triangles) and two subjects, one with detail correction data.
// Deterministic, so a finding replays against the same bank.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "store/bank.h"

namespace skinbank::fuzz {

inline store::TemplateRecord seed_template() {
  store::TemplateRecord t;
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 6; ++x) t.mesh.vertices.push_back({float(x), float(y), 0.1f * float((x * y) % 3)});
  for (std::uint32_t y = 0; y < 5; ++y)
    for (std::uint32_t x = 0; x < 5; ++x) {
      const std::uint32_t a = y * 6 + x;
      t.mesh.faces.push_back({a, a + 1, a + 6});
      t.mesh.faces.push_back({a + 1, a + 7, a + 6});
    }
  const char* names[] = {"nose_tip", "chin", "brow", "eye_left", "eye_right", "mouth"};
  for (std::uint32_t i = 0; i < 6; ++i) {
    t.landmark_names.push_back(names[i]);
    t.landmark_vertices.push_back(i * 6 + i % 6);
  }
  t.source = "grid.obj";
  return t;
}

//! Writes the seed bank to path (replacing nothing: path must not exist).
inline void write_seed_bank(const std::filesystem::path& path) {
  const store::TemplateRecord tmpl = seed_template();
  store::Bank bank = store::Bank::create(path, tmpl);
  for (int s = 0; s < 2; ++s) {
    store::SubjectHeader h;
    store::SubjectInfo& info = h.info;
    info.id = s == 0 ? "a" : "b";
    info.source_file = info.id + ".ply";
    info.source_hash = "xxh3-64:00000000000000" + std::to_string(10 + s);
    const std::uint64_t n = 300 + 37 * s;
    info.vertex_count = n;
    info.base_loop_levels = 0;
    info.domain_levels = 1;
    info.fit_rms = 1e-3;
    info.fit_max = 1e-2;
    info.parameters_json = R"({"max_offset":0.02,"alpha":-0.01,"beta":1.01,"nested":{"a":[1,2,{"b":null}]}})";
    info.tool_version = SKINBANK_VERSION;
    info.created_utc = "2024-01-01T00:00:00Z";
    info.to_scan.scale = 2.0 + s;
    info.to_scan.translation = {1, 2, 3};
    h.base_vertices = tmpl.mesh.vertices;
    for (Vec3f& p : h.base_vertices) p = p * float(info.to_scan.scale);
    h.base_faces = tmpl.mesh.faces;
    store::SubjectWriter w = bank.begin_subject(h, false);
    const std::uint32_t domain = std::uint32_t(tmpl.mesh.faces.size() * 4);
    std::vector<SkinTuple> tuples(n);
    std::vector<Vec3f> unmapped;
    std::vector<Tri> faces;
    for (std::uint64_t i = 0; i < n; ++i) {
      if (i % 9 == 4) {
        unmapped.push_back({float(i % 6), float(i % 5), 0.5f});
      } else {
        tuples[i] = SkinTuple{std::uint32_t(i * 7 % domain), 0.25f, 0.5f, 0.001f * float(i % 5)};
      }
      if (i + 2 < n) faces.push_back({std::uint32_t(i), std::uint32_t(i + 1), std::uint32_t(i + 2)});
    }
    w.append_skin(tuples, unmapped);
    w.append_faces(faces);
    info.triangle_count = faces.size();
    info.mapped_count = n - unmapped.size();
    info.covered_count = info.mapped_count;
    w.commit(info);
  }
}

}  // namespace skinbank::fuzz

#pragma once
// Synthetic banks for the store tests: a small template and deterministic subjects whose every
// value can be regenerated from a seed (so a forked child and its parent agree without sharing
// memory), written in uneven chunk sizes and compared bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "store/bank.h"

namespace skinbank::store::testing {

inline TemplateRecord small_template() {
  TemplateRecord t;
  t.mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5f}, {-0.0f, 2, 1e-38f}};
  t.mesh.faces = {{0, 1, 2}, {1, 3, 2}, {2, 3, 4}};
  t.landmark_names = {"nose_tip", "chin", "pupil_left"};
  t.landmark_vertices = {3, 0, 4};
  t.source = "canonical_face_model.obj";
  return t;
}

//! A template whose faces after one Loop step (4x) match make_subject's 120 base faces.
inline TemplateRecord matching_template() {
  TemplateRecord t = small_template();
  t.mesh.faces.clear();
  for (std::uint32_t i = 0; i < 30; ++i) t.mesh.faces.push_back({i % 5, (i + 1) % 5, (i + 2) % 5});
  return t;
}

struct SyntheticSubject {
  SubjectHeader header;
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> unmapped_positions;  // in the order of the unmapped tuples
  std::vector<Tri> faces;

  const SubjectInfo& info() const { return header.info; }
};

//! A subject of `vertices` skin tuples (about one in 9 unmapped) and `triangles` faces. Values
//! include -0, denormals and large magnitudes so that a lossy path would show.
inline SyntheticSubject make_subject(const std::string& id, std::uint64_t vertices, std::uint64_t triangles,
                                     std::uint32_t seed) {
  SyntheticSubject s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(-1.f, 1.f);
  const std::uint32_t base_faces = 120;
  const std::uint32_t domain_levels = 2;
  const std::uint32_t domain_triangles = base_faces << (2 * domain_levels);
  for (std::uint32_t i = 0; i < 80; ++i) s.header.base_vertices.push_back({unit(rng), unit(rng), unit(rng)});
  for (std::uint32_t i = 0; i < base_faces; ++i)
    s.header.base_faces.push_back({i % 80, (i * 7 + 1) % 80, (i * 13 + 2) % 80});

  s.tuples.resize(vertices);
  std::uint64_t mapped = 0;
  for (std::uint64_t i = 0; i < vertices; ++i) {
    SkinTuple& t = s.tuples[i];
    if (rng() % 9 == 0) {
      t = SkinTuple{};
      s.unmapped_positions.push_back({unit(rng) * 100.f, unit(rng) * 1e-30f, -0.0f});
    } else {
      t.triangle = rng() % domain_triangles;
      t.u = std::fabs(unit(rng));
      t.v = (i % 1000 == 0) ? -0.0f : std::fabs(unit(rng)) * (1.f - t.u);
      t.d = (i % 777 == 0) ? std::numeric_limits<float>::denorm_min() : unit(rng) * 1e-3f;
      ++mapped;
    }
  }
  s.faces.resize(triangles);
  const auto vmax = static_cast<std::uint32_t>(std::max<std::uint64_t>(vertices, 1));
  for (std::uint64_t i = 0; i < triangles; ++i)
    s.faces[i] = {std::uint32_t(rng() % vmax), std::uint32_t(rng() % vmax), std::uint32_t(rng() % vmax)};

  SubjectInfo& info = s.header.info;
  info.id = id;
  info.source_file = id + ".ply";
  info.source_hash = "xxh3-64:0123456789abcdef";
  info.vertex_count = vertices;
  info.triangle_count = triangles;
  info.mapped_count = mapped;
  info.covered_count = std::min<std::uint64_t>(vertices, mapped + 3);
  info.base_loop_levels = 1;
  info.domain_levels = domain_levels;
  info.fit_rms = 0.00123456789012345;
  info.fit_max = 1.0 / 3.0;
  info.parameters_json = R"({"rbf":{"kernel":"thin-plate"},"levels":[1,2],"note":"µm ünïcödé"})";
  info.tool_version = "0.1.0-test";
  info.created_utc = "2026-12-13T19:00:00Z";
  info.to_scan.scale = 12.5;
  info.to_scan.rotation = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  info.to_scan.translation = {1.5, -2.25, 1e-300};
  return s;
}

//! Uneven piece sizes, cycling, so appends straddle the 64K-row chunk boundaries in every way.
inline std::vector<std::size_t> odd_pieces() { return {1, 7, 65535, 3, 65537, 100003, 12345, 2}; }

//! The unmapped positions that belong to tuples [first, first + n).
inline std::span<const Vec3f> unmapped_of(const SyntheticSubject& s, std::size_t first, std::size_t n,
                                          std::size_t& unmapped_cursor) {
  std::size_t k = 0;
  for (std::size_t i = first; i < first + n; ++i) k += s.tuples[i].mapped() ? 0 : 1;
  std::span<const Vec3f> part(s.unmapped_positions.data() + unmapped_cursor, k);
  unmapped_cursor += k;
  return part;
}

//! Appends all of s in odd pieces; after_each (if any) runs after every append call.
template <class AfterEach>
void append_all(SubjectWriter& writer, const SyntheticSubject& s, AfterEach&& after_each) {
  const auto pieces = odd_pieces();
  std::size_t unmapped_cursor = 0, piece = 0;
  for (std::size_t first = 0; first < s.tuples.size(); ++piece) {
    const std::size_t n = std::min(pieces[piece % pieces.size()], s.tuples.size() - first);
    auto positions = unmapped_of(s, first, n, unmapped_cursor);
    writer.append_skin(std::span(s.tuples).subspan(first, n), positions);
    first += n;
    after_each();
  }
  for (std::size_t first = 0; first < s.faces.size(); ++piece) {
    const std::size_t n = std::min(pieces[(piece * 3) % pieces.size()], s.faces.size() - first);
    writer.append_faces(std::span(s.faces).subspan(first, n));
    first += n;
    after_each();
  }
}

inline void add_subject(Bank& bank, const SyntheticSubject& s, bool replace = false) {
  SubjectWriter writer = bank.begin_subject(s.header, replace);
  append_all(writer, s, [] {});
  writer.commit(s.info());
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

inline void expect_same_info(const SubjectInfo& a, const SubjectInfo& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.source_file, b.source_file);
  EXPECT_EQ(a.source_hash, b.source_hash);
  EXPECT_EQ(a.vertex_count, b.vertex_count);
  EXPECT_EQ(a.triangle_count, b.triangle_count);
  EXPECT_EQ(a.mapped_count, b.mapped_count);
  EXPECT_EQ(a.covered_count, b.covered_count);
  EXPECT_EQ(a.base_loop_levels, b.base_loop_levels);
  EXPECT_EQ(a.domain_levels, b.domain_levels);
  EXPECT_EQ(a.fit_rms, b.fit_rms);
  EXPECT_EQ(a.fit_max, b.fit_max);
  EXPECT_EQ(a.parameters_json, b.parameters_json);
  EXPECT_EQ(a.tool_version, b.tool_version);
  EXPECT_EQ(a.created_utc, b.created_utc);
  EXPECT_EQ(a.to_scan.scale, b.to_scan.scale);
  EXPECT_EQ(a.to_scan.rotation, b.to_scan.rotation);
  EXPECT_EQ(a.to_scan.translation, b.to_scan.translation);
}

//! Reads the subject back in pieces of `piece` rows and checks every byte.
inline void expect_subject_identical(const Bank& bank, const SyntheticSubject& s, std::size_t piece = 50000) {
  ASSERT_TRUE(bank.contains(s.info().id));
  expect_same_info(bank.info(s.info().id), s.info());
  EXPECT_TRUE(same_bytes(bank.base_vertices(s.info().id), s.header.base_vertices));
  SubjectReader reader = bank.open_subject(s.info().id);
  expect_same_info(reader.info(), s.info());
  EXPECT_TRUE(same_bytes(reader.base_vertices(), s.header.base_vertices));
  EXPECT_TRUE(same_bytes(reader.base_faces(), s.header.base_faces));

  std::vector<SkinTuple> tuples(s.tuples.size());
  for (std::size_t first = 0; first < tuples.size(); first += piece)
    reader.read_skin(first, std::span(tuples).subspan(first, std::min(piece, tuples.size() - first)));
  EXPECT_TRUE(same_bytes(tuples, s.tuples)) << "skin of " << s.info().id;

  ASSERT_EQ(reader.unmapped_count(), s.unmapped_positions.size());
  std::vector<std::uint32_t> vertex(s.unmapped_positions.size());
  std::vector<Vec3f> position(s.unmapped_positions.size());
  reader.read_unmapped(0, vertex, position);
  EXPECT_TRUE(same_bytes(position, s.unmapped_positions)) << "unmapped positions of " << s.info().id;
  std::vector<std::uint32_t> expected_vertex;
  for (std::size_t i = 0; i < s.tuples.size(); ++i)
    if (!s.tuples[i].mapped()) expected_vertex.push_back(std::uint32_t(i));
  EXPECT_TRUE(same_bytes(vertex, expected_vertex)) << "unmapped vertex indices of " << s.info().id;

  std::vector<Tri> faces(s.faces.size());
  for (std::size_t first = 0; first < faces.size(); first += piece)
    reader.read_faces(first, std::span(faces).subspan(first, std::min(piece, faces.size() - first)));
  EXPECT_TRUE(same_bytes(faces, s.faces)) << "faces of " << s.info().id;
}

//! Runs f and returns the StoreError message it threw ("" and a test failure if it threw nothing).
template <class F>
std::string store_error_of(F&& f) {
  try {
    f();
  } catch (const StoreError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a StoreError";
  return {};
}

}  // namespace skinbank::store::testing

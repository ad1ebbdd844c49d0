// The correction group of a subject: written with the subject, read back exactly, absent
// for subjects written without it, and checked against the subject on both sides.
#include <gtest/gtest.h>

#include "store/bank.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using testing::add_subject;
using testing::append_all;
using testing::make_subject;
using testing::small_template;

//! A consistent record for s: every unmapped vertex with index < half a hole in one of two clusters,
//! the others outside; three mapped vertices as centers.
CorrectionRecord record_for(const testing::SyntheticSubject& s) {
  CorrectionRecord c;
  c.neighbours = 12;
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < s.tuples.size(); ++i) {
    if (s.tuples[i].mapped()) {
      if (c.center_vertex.size() < 3) {
        c.center_vertex.push_back(i);
        c.center_position.push_back({float(i), -0.0f, 1e-30f});
        c.center_tuple.push_back(s.tuples[i]);
      }
      continue;
    }
    const bool hole = i < s.tuples.size() / 2;
    c.unmapped_covered.push_back(hole ? 1 : 0);
    c.unmapped_cluster.push_back(hole ? k++ % 2 : CorrectionRecord::kOutside);
  }
  c.cluster_start = {0, 2, 3};
  c.cluster_centers = {0, 2, 1};
  c.outside_centers = {1, 2};
  return c;
}

TEST(BankCorrection, RoundTripsExactlyAndOldSubjectsHaveNone) {
  TempDir dir;
  const auto s = make_subject("with", 5000, 9000, 3), old = make_subject("old", 2000, 3000, 4);
  const CorrectionRecord c = record_for(s);
  {
    Bank bank = Bank::create(dir / "bank.h5", small_template());
    SubjectWriter w = bank.begin_subject(s.header, false);
    append_all(w, s, [] {});
    w.write_correction(c);
    EXPECT_THROW(w.write_correction(c), StoreError);  // at most once
    w.commit(s.info());
    add_subject(bank, old);
  }
  Bank bank = Bank::open(dir / "bank.h5", OpenMode::ReadOnly);
  SubjectReader r = bank.open_subject("with");
  const std::optional<CorrectionRecord> back = r.read_correction();
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->neighbours, 12u);
  EXPECT_EQ(back->unmapped_covered, c.unmapped_covered);
  EXPECT_EQ(back->unmapped_cluster, c.unmapped_cluster);
  EXPECT_EQ(back->cluster_start, c.cluster_start);
  EXPECT_EQ(back->cluster_centers, c.cluster_centers);
  EXPECT_EQ(back->outside_centers, c.outside_centers);
  EXPECT_EQ(back->center_vertex, c.center_vertex);
  EXPECT_TRUE(testing::same_bytes(back->center_position, c.center_position));
  ASSERT_EQ(back->center_tuple.size(), c.center_tuple.size());
  for (std::size_t i = 0; i < c.center_tuple.size(); ++i) {
    EXPECT_EQ(back->center_tuple[i].triangle, c.center_tuple[i].triangle);
    EXPECT_EQ(back->center_tuple[i].d, c.center_tuple[i].d);
  }
  EXPECT_FALSE(bank.open_subject("old").read_correction().has_value());
}

TEST(BankCorrection, InconsistentRecordsAreRefusedBeforeAnythingIsWritten) {
  TempDir dir;
  const auto s = make_subject("s", 3000, 100, 5);
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  {
    SubjectWriter w = bank.begin_subject(s.header, false);
    EXPECT_THROW(w.write_correction(record_for(s)), StoreError);  // skin not appended yet
  }
  SubjectWriter w = bank.begin_subject(s.header, false);
  append_all(w, s, [] {});
  const CorrectionRecord good = record_for(s);
  const auto expect_refused = [&](auto change, const char* what) {
    CorrectionRecord c = good;
    change(c);
    try {
      w.write_correction(c);
      ADD_FAILURE() << what << " was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("correction data"), std::string::npos) << e.what();
    }
  };
  expect_refused([](CorrectionRecord& c) { c.unmapped_covered.pop_back(); }, "a short covered list");
  expect_refused([](CorrectionRecord& c) { c.unmapped_cluster[0] = 9; }, "a cluster out of range");
  expect_refused([](CorrectionRecord& c) { c.unmapped_cluster[0] = CorrectionRecord::kOutside; },
                 "an outside hole");
  expect_refused([](CorrectionRecord& c) { c.cluster_start = {0, 3, 2}; }, "decreasing offsets");
  expect_refused([](CorrectionRecord& c) { c.outside_centers.push_back(3); }, "a center row out of range");
  expect_refused([](CorrectionRecord& c) { std::swap(c.center_vertex[0], c.center_vertex[1]); },
                 "unsorted centers");
  expect_refused([](CorrectionRecord& c) { c.center_tuple[0] = SkinTuple{}; }, "an unmapped center");
  expect_refused([](CorrectionRecord& c) { c.center_position[1].x = NAN; }, "a non-finite center");
  w.write_correction(good);  // the refusals left the writer usable
  w.commit(s.info());
  EXPECT_TRUE(bank.open_subject("s").read_correction().has_value());
}

}  // namespace
}  // namespace skinbank::store

namespace skinbank::store {
namespace {

TEST(BankTwoStage, RoundTripsAndTheSkinMayReferToTheSimplifiedDomain) {
  TempDir dir;
  auto s = testing::make_subject("two", 3000, 100, 9);
  // A simplified model of 800 triangles with one Loop level: its domain has 3,200 triangles, more
  // than the base domain's 1,920, and the skin refers to them.
  TwoStageRecord t;
  t.levels = 1;
  for (std::uint32_t i = 0; i < 30; ++i) t.simplified.vertices.push_back({float(i), float(i * i), 1});
  for (std::uint32_t i = 0; i < 800; ++i) t.simplified.faces.push_back({i % 30, (i + 1) % 30, (i + 2) % 30});
  t.tuples.resize(30);
  for (std::uint32_t i = 0; i < 30; ++i)
    if (i % 3) t.tuples[i] = {i, 0.25f, 0.25f, 0.5f};
  t.correction.neighbours = 4;
  for (std::uint32_t i = 0; i < 30; ++i)
    if (!t.tuples[i].mapped()) {
      t.correction.unmapped_covered.push_back(0);
      t.correction.unmapped_cluster.push_back(CorrectionRecord::kOutside);
    }
  t.correction.cluster_start = {0};
  t.correction.center_vertex = {1, 2};
  t.correction.center_position = {t.simplified.vertices[1], t.simplified.vertices[2]};
  t.correction.center_tuple = {t.tuples[1], t.tuples[2]};
  t.correction.outside_centers = {0, 1};
  const std::uint64_t base_domain = std::uint64_t(s.header.base_faces.size()) << (2 * s.info().domain_levels);
  for (std::size_t i = 0; i < s.tuples.size(); ++i)
    if (s.tuples[i].mapped()) s.tuples[i].triangle = std::uint32_t((base_domain + i) % 3200);
  ASSERT_GT(3200u, base_domain);
  {
    Bank bank = Bank::create(dir / "bank.h5", small_template());
    SubjectWriter w = bank.begin_subject(s.header, false);
    append_all(w, s, [] {});
    TwoStageRecord bad = t;
    bad.simplified.faces[0][0] = 30;
    EXPECT_THROW(w.write_two_stage(bad), InvalidInput);
    w.write_two_stage(t);
    w.commit(s.info());
  }
  Bank bank = Bank::open(dir / "bank.h5", OpenMode::ReadOnly);
  SubjectReader r = bank.open_subject("two");
  std::vector<SkinTuple> back(s.tuples.size());
  r.read_skin(0, back);  // triangles beyond the base domain are fine for a two-stage subject
  EXPECT_EQ(back[5].triangle, s.tuples[5].triangle);
  const std::optional<TwoStageRecord> got = r.read_two_stage();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->levels, 1u);
  EXPECT_EQ(got->simplified.faces, t.simplified.faces);
  EXPECT_TRUE(testing::same_bytes(got->simplified.vertices, t.simplified.vertices));
  EXPECT_EQ(got->tuples[4].triangle, 4u);
  EXPECT_EQ(got->correction.outside_centers, t.correction.outside_centers);
  EXPECT_FALSE(r.read_correction().has_value());
}

}  // namespace
}  // namespace skinbank::store

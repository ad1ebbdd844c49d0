// The plain summary reader against nlohmann's: where the plain reader reads a text, it gives what
// nlohmann's reading gives, field for field; what it declines, parse_summary still reads.
#include "store/detail/plain_summary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "store/detail/bank_internal.h"

namespace skinbank::store::detail {
namespace {

SubjectInfo sample_info() {
  SubjectInfo i;
  i.id = "f26-000123";
  i.source_file = "f26 scan (copy).ply";
  i.source_hash = "xxh3-64:0123456789abcdef";
  i.vertex_count = 8597954;
  i.triangle_count = 17195904;
  i.mapped_count = 1413870;
  i.covered_count = 1413877;
  i.base_loop_levels = 1;
  i.domain_levels = 2;
  i.fit_rms = 0.0001722585062084928;
  i.fit_max = 1.2425602474526723e-3;
  i.parameters_json =
      R"({"alpha":-0.01,"front":"searched","path":"C:\\scans\\a\tb","point_check":{"worst_point":59}})";
  i.tool_version = "skinbank 0.9.0";
  i.created_utc = "2026-12-25T07:22:40Z";
  i.to_scan = {9.296564373967653,
               {0.99989627, 0.01098873, 0.00931123, -0.01005166, 0.99539617, -0.0953175, -0.01031579,
                0.09521402, -0.0},
               {-1.83201777, -22.93716807, 1e-300}};
  i.fit_quality = 0.8334753746802207;
  i.fit_coverage = 1.0;
  i.landmark_residual = NAN;  // written as null
  i.detection_score = 2.5763910450471754;
  i.landmark_method = "image";
  i.forced = true;
  i.texture_file = "skin.png";
  i.texture_source = "/data/skin.png";
  i.texture_hash = "xxh3-64:fedcba9876543210";
  return i;
}

TEST(PlainSummary, ReadsWhatSummaryTextWritesAsTheAttributesSayIt) {
  const SubjectInfo info = sample_info();
  const std::optional<std::string> text = summary_text(info);
  ASSERT_TRUE(text);
  const std::optional<SubjectInfo> plain = parse_plain_summary(*text);
  ASSERT_TRUE(plain) << *text;
  EXPECT_EQ(info_difference(*plain, info), "");
  const std::optional<SubjectInfo> general = parse_summary_json(*text);
  ASSERT_TRUE(general);
  EXPECT_EQ(info_difference(*plain, *general), "");
  EXPECT_TRUE(std::isnan(plain->landmark_residual));
  EXPECT_TRUE(std::signbit(plain->to_scan.rotation[8]));  // -0.0 kept
}

// Texts the plain reader leaves to nlohmann, which still reads them.
TEST(PlainSummary, DeclinesWhatIsNotThePlainFormAndParseSummaryStillReadsIt) {
  const std::string text = *summary_text(sample_info());
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  // Each is read by nlohmann, and the same as the original but for what was changed.
  const std::string unicode = with("\"f26 scan", "\"f\\u0032\\u0036 scan");
  const std::string utf8 = with("f26 scan (copy)", "f26 sc\xc3\xa9n (copy)");
  const std::string float_count = with("\"vertex_count\":8597954", "\"vertex_count\":8597954.0");
  const std::string extra_key = with("{", "{\"zz\":[1,2],");
  const std::string del = with("skin.png\"", "skin.png\x7f\"");
  for (const std::string* t : {&unicode, &utf8, &float_count, &extra_key, &del}) {
    EXPECT_FALSE(parse_plain_summary(*t)) << *t;
    EXPECT_TRUE(parse_summary(*t)) << *t;
  }
  EXPECT_EQ(parse_summary(unicode)->source_file, "f26 scan (copy).ply");
  EXPECT_EQ(parse_summary(utf8)->source_file, "f26 sc\xc3\xa9n (copy).ply");
  EXPECT_EQ(parse_summary(float_count)->vertex_count, 8597954u);
  // Not summaries at all: neither reads them.
  const std::string twice = with("{", "{\"id\":\"other\",");
  const std::string missing = with("\"forced\":true,", "");
  const std::string trailing = text + " x";
  const std::string wrong_type = with("\"forced\":true", "\"forced\":1");
  for (const std::string* t : {&missing, &trailing, &wrong_type}) {
    EXPECT_FALSE(parse_plain_summary(*t)) << *t;
    EXPECT_FALSE(parse_summary(*t)) << *t;
  }
  EXPECT_FALSE(parse_plain_summary(twice));  // nlohmann keeps the last of two
  EXPECT_EQ(parse_summary(twice)->id, "f26-000123");
}

// Integers where reals are read, as nlohmann converts them; "-0" is 0.
TEST(PlainSummary, NumbersAreNlohmannsDoubles) {
  const std::string text = *summary_text(sample_info());
  for (const char* number : {"-0", "0", "7", "-12", "18446744073709551615", "18446744073709551616",
                             "-9223372036854775809", "1e-320", "2.5E+3", "0.1", "1e308"}) {
    std::string t = text;
    const std::string from = "\"fit_quality\":0.8334753746802207";
    t.replace(t.find(from), from.size(), std::string("\"fit_quality\":") + number);
    const std::optional<SubjectInfo> plain = parse_plain_summary(t), general = parse_summary_json(t);
    ASSERT_TRUE(plain) << number;
    ASSERT_TRUE(general) << number;
    EXPECT_EQ(info_difference(*plain, *general), "") << number;
    EXPECT_EQ(std::signbit(plain->fit_quality), std::signbit(general->fit_quality)) << number;
  }
  for (const char* bad : {"01", "+1", ".5", "1.", "1e", "--1", "1e999", "NaN"}) {
    std::string t = text;
    const std::string from = "\"fit_quality\":0.8334753746802207";
    t.replace(t.find(from), from.size(), std::string("\"fit_quality\":") + bad);
    EXPECT_FALSE(parse_plain_summary(t)) << bad;
  }
}

// Damaged texts: wherever the plain reader reads one, nlohmann reads the same.
TEST(PlainSummary, OnDamagedTextsItNeverDisagreesWithNlohmann) {
  const std::string text = *summary_text(sample_info());
  std::mt19937 rng(5);
  const std::string alphabet = "{}[],:\"\\0123456789.-+eEtrufalsn \x7f\xc3";
  int read = 0;
  for (int k = 0; k < 20000; ++k) {
    std::string t = text;
    const int edits = 1 + int(rng() % 3);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % t.size();
      switch (rng() % 3) {
        case 0:
          t[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          t.erase(at, 1 + rng() % 4);
          break;
        default:
          t.insert(at, 1, alphabet[rng() % alphabet.size()]);
          break;
      }
    }
    const std::optional<SubjectInfo> plain = parse_plain_summary(t);
    if (!plain) continue;
    ++read;
    const std::optional<SubjectInfo> general = parse_summary_json(t);
    ASSERT_TRUE(general) << t;
    ASSERT_EQ(info_difference(*plain, *general), "") << t;
  }
  EXPECT_GT(read, 1000);  // many edits keep a summary (a digit for a digit, a letter in a string)
}

}  // namespace
}  // namespace skinbank::store::detail

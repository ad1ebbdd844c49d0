// The one description of the operations' options: parsing, checks, stored parameters, manifests.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <set>

#include "pipeline/build.h"
#include "pipeline/operation_options.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using pipeline::OptionError;

//! The problem an OptionError names for `option`, or "" when nothing was thrown.
template <class F>
std::string problem_of(const std::string& option, F&& f) {
  try {
    f();
  } catch (const OptionError& e) {
    EXPECT_EQ(e.option(), option) << e.what();
    return e.problem();
  }
  return "";
}

TEST(OptionTable, NumbersThatAreNotFiniteOrOutOfRangeAreRefusedNamingTheOption) {
  const auto& add = pipeline::add_options();
  for (const char* text : {"nan", "inf", "-inf", "0", "-1"}) {
    pipeline::AddOptions o;
    EXPECT_NE(problem_of("max_offset", [&] { add.set_text(o, "max_offset", text); }), "") << text;
    EXPECT_EQ(o.mapping.max_offset, pipeline::AddOptions{}.mapping.max_offset);
  }
  pipeline::AddOptions o;
  EXPECT_EQ(problem_of("max_offset", [&] { add.set_text(o, "max_offset", "nan"); }),
            "nan is not a finite number");
  EXPECT_EQ(problem_of("max_offset", [&] { add.set_text(o, "max_offset", "0"); }), "must be positive, not 0");
  EXPECT_EQ(problem_of("footprint", [&] { add.set_text(o, "footprint", "nan"); }),
            "nan is not a finite number");
  EXPECT_EQ(problem_of("domain_levels", [&] { add.set_text(o, "domain_levels", "5"); }),
            "must be 0 to 4, not 5");
  EXPECT_EQ(problem_of("stages", [&] { add.set_text(o, "stages", "3"); }), "must be 1 or 2, not 3");
  EXPECT_EQ(problem_of("stages", [&] { add.set_text(o, "stages", "1.5"); }), "'1.5' is not a whole number");
  EXPECT_EQ(problem_of("unit", [&] { add.set_text(o, "unit", "km"); }), "must be mm, cm or m, not 'km'");
  EXPECT_EQ(problem_of("up", [&] { add.set_text(o, "up", "sideways"); }),
            "'sideways' is not an axis (use +x, -y, z or x,y,z)");
  EXPECT_EQ(problem_of("force", [&] { add.set_text(o, "force", "maybe"); }),
            "'maybe' is not yes or no (1 or 0, true or false)");
  EXPECT_NE(problem_of("id", [&] { add.set_text(o, "id", ""); }), "");
  add.set_text(o, "max_offset", "0.03");
  add.set_text(o, "unit", "cm");
  add.set_text(o, "force", "yes");
  EXPECT_EQ(o.mapping.max_offset, 0.03);
  EXPECT_EQ(o.unit, pipeline::LengthUnit::Centimetre);
  EXPECT_TRUE(o.fit.force);
}

TEST(OptionTable, TypedValuesAreCheckedAsTextIs) {
  const auto& add = pipeline::add_options();
  pipeline::AddOptions o;
  EXPECT_EQ(problem_of("max_offset",
                       [&] { add.set_value(o, "max_offset", std::numeric_limits<double>::quiet_NaN()); }),
            "nan is not a finite number");
  EXPECT_NE(problem_of("max_offset", [&] { add.set_value(o, "max_offset", -1.0); }), "");
  EXPECT_NE(problem_of("replace", [&] { add.set_value(o, "replace", std::string("yes")); }), "");
  EXPECT_NE(problem_of("stages", [&] { add.set_value(o, "stages", 2.0); }), "");  // not a whole number
  add.set_value(o, "max_offset", std::int64_t(1));                                // an integer is a number
  EXPECT_EQ(o.mapping.max_offset, 1.0);
}

TEST(OptionTable, TheLibraryValidatesWhatACallerSetDirectly) {
  pipeline::AddOptions o;
  o.scan = testing::data_path("facefuns/f26.ply");
  o.mapping.max_offset = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(problem_of("max_offset", [&] { pipeline::validate(o); }), "nan is not a finite number");
  o.mapping.max_offset = 0.02;
  o.fit.fit.footprint = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(problem_of("footprint", [&] { pipeline::validate(o); }), "nan is not a finite number");
  o.fit.fit.footprint = 2;
  o.correction.neighbours = 0;
  EXPECT_EQ(problem_of("correction_neighbours", [&] { pipeline::validate(o); }), "must be 1 to 64, not 0");
  o.correction.neighbours = 12;
  EXPECT_NO_THROW(pipeline::validate(o));
  pipeline::ReconstituteOptions r;
  r.skin = "f26";
  r.exaggeration.factor = std::numeric_limits<double>::infinity();
  EXPECT_EQ(problem_of("exaggerate", [&] { pipeline::validate(r); }), "inf is not a finite number");
}

// augment reconstitutes on a fresh fit that `shape` names in messages ("<scan.ply>"), not a subject.
TEST(OptionTable, AShapeGivenAsABaseNeedNotBeASubjectId) {
  pipeline::ReconstituteOptions r;
  r.skin = "f26";
  r.shape = "<f46.ply>";
  EXPECT_NE(problem_of("shape", [&] { pipeline::validate(r); }), "");
  r.base.emplace();
  EXPECT_NO_THROW(pipeline::validate(r));
}

TEST(OptionTable, OldNamesAreAliasesOfTheOneName) {
  const auto& add = pipeline::add_options();
  EXPECT_EQ(add.find("tolerance")->spec.name, "candidate_tolerance");
  EXPECT_EQ(add.find("neighbours")->spec.name, "correction_neighbours");
  EXPECT_EQ(add.find("neighbour-radius")->spec.name, "correction_radius");
  EXPECT_EQ(pipeline::reconstitute_options().find("exaggeration")->spec.name, "exaggerate");
  EXPECT_EQ(add.find("no_such_option"), nullptr);
  pipeline::AddOptions o;
  try {
    add.set_text(o, "max_ofset", "1");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "unknown option 'max_ofset' (did you mean 'max_offset'?)");
  }
}

TEST(OptionTable, NearestNameIsAPlausibleTypoOnly) {
  const std::vector<std::string> commands = {"add", "list", "info", "fit", "reconstitute", "render"};
  EXPECT_EQ(pipeline::nearest_name("lst", commands), "list");
  EXPECT_EQ(pipeline::nearest_name("reconstiute", commands), "reconstitute");
  EXPECT_EQ(pipeline::nearest_name("exagerate", {"exaggerate", "center", "weights"}), "exaggerate");
  EXPECT_EQ(pipeline::nearest_name("zzzzzz", commands), "");
  EXPECT_EQ(pipeline::nearest_name("list", commands), "");  // not a typo
}

// The stored parameters keep the keys and values banks have always had, so the same inputs give the
// same bank bytes.
TEST(OptionTable, StoredParametersKeepTheBanksKeys) {
  pipeline::AddOptions o;
  nlohmann::json p;
  pipeline::add_options().store(o, p);
  std::set<std::string> keys;
  for (const auto& [k, v] : p.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"alpha", "beta", "candidate_tolerance", "correction_neighbours",
                                         "correction_radius", "domain_levels", "max_error", "max_offset",
                                         "simplified_levels", "simplified_triangles", "stages"}));
  EXPECT_EQ(p["candidate_tolerance"].dump(), "0.02");
  EXPECT_EQ(p["correction_neighbours"].dump(), "12");
  EXPECT_EQ(p["max_error"].dump(), "1e-06");
  o.unit = pipeline::LengthUnit::Millimetre;
  pipeline::add_options().store(o, p);
  EXPECT_EQ(p["units"], "mm");  // the bank's spelling of `unit`
}

TEST(OptionTable, HelpSaysTheDefaultUnitAndRangeOnce) {
  const auto& add = pipeline::add_options();
  const auto* max_offset = add.find("max_offset");
  EXPECT_EQ(pipeline::option_help(max_offset->spec, add.default_value(*max_offset)),
            "Largest offset |d| a mapped vertex may have (relative to the domain's bounding-box diagonal; "
            "default 0.02; positive)");
  for (const auto& opt : add.options)
    EXPECT_EQ(opt.spec.help.find("default"), std::string::npos) << opt.spec.name;
}

TEST(OptionTable, ManifestColumnsComeFromTheDescription) {
  testing::TempDir dir;
  const std::filesystem::path manifest = dir / "m.csv";
  std::ofstream(manifest) << "id,scan,stages,unit,max_offset\n";
  pipeline::AddOptions defaults;
  try {
    pipeline::read_build_manifest(manifest, defaults, false);
    FAIL();
  } catch (const FormatError& e) {  // max_offset is not a manifest column
    EXPECT_NE(
        std::string(e.what()).find("unknown column 'max_offset' (columns: id, scan, unit, landmarks, up, "
                                   "front, force, domain_levels, stages, simplified_triangles, "
                                   "simplified_levels)"),
        std::string::npos)
        << e.what();
  }
  std::ofstream(manifest) << "id,scan,stages,unit,domain-levels\na,a.ply,2,mm,3\nb,b.ply,3,,\nc,c.ply,,km,\n";
  const std::vector<pipeline::BuildRow> rows = pipeline::read_build_manifest(manifest, defaults, false);
  ASSERT_EQ(rows.size(), 3u);
  ASSERT_TRUE(rows[0].add);
  EXPECT_EQ(rows[0].add->stages, 2);
  EXPECT_EQ(rows[0].add->unit, pipeline::LengthUnit::Millimetre);
  EXPECT_EQ(rows[0].add->domain_levels, 3);
  EXPECT_EQ(rows[1].error, "column stages: must be 1 or 2, not 3");
  EXPECT_EQ(rows[2].error, "column unit: must be mm, cm or m, not 'km'");
}

// docs/options.md is the tables' text: a change of an option shows in the docs. SKINBANK_PRINT_OPTIONS=1
// prints the text (to write the file from).
TEST(OptionTable, TheDocsAreTheTablesText) {
  const std::string text = pipeline::options_reference();
  if (const char* print = std::getenv("SKINBANK_PRINT_OPTIONS"); print && std::string(print) == "1")
    std::cout << text;
  std::ifstream in(std::filesystem::path(SKINBANK_SOURCE_DIR) / "docs" / "options.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(doc, text) << "docs/options.md differs from the option tables; SKINBANK_PRINT_OPTIONS=1 "
                          "option_table_test --gtest_filter=*Docs* prints the new text";
  EXPECT_NE(
      text.find(
          "| `max_offset` | number | relative to the domain's bounding-box diagonal | 0.02 | positive |"),
      std::string::npos);
}

}  // namespace
}  // namespace skinbank

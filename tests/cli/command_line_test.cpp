// The command line's conventions: every usage error exits 2 naming the flag (a value checked by the
// options' one description), the nearest command or flag suggested, errors as JSON with --json,
// the old flag names kept. No scan is fitted here: every command stops at its options.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

void expect_usage_error(const std::string& args, const std::string& message) {
  const Outcome r = run(args);
  EXPECT_EQ(r.code, 2) << args << ": " << r.out;
  EXPECT_NE(r.out.find(message), std::string::npos) << args << ": expected '" << message << "' in " << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "one line: " << r.out;
}

class CommandLine : public ::testing::Test {
 protected:
  testing::TempDir dir_;
  std::filesystem::path bank_ = dir_ / "new.h5";
  std::string scan_ = q(testing::data_path("facefuns/f26.ply"));
};

TEST_F(CommandLine, ValuesThatAreNotFiniteOrOutOfRangeAreUsageErrorsNamingTheFlag) {
  const std::string add = "add " + q(bank_) + " " + scan_;
  expect_usage_error(add + " --max-offset nan", "skinbank add: --max-offset: nan is not a finite number");
  expect_usage_error(add + " --max-offset inf", "--max-offset: inf is not a finite number");
  expect_usage_error(add + " --max-offset -1", "--max-offset: must be positive, not -1");
  expect_usage_error(add + " --footprint nan", "--footprint: nan is not a finite number");
  expect_usage_error(add + " --normal-agreement 2", "--normal-agreement: must be 0 to 1, not 2");
  expect_usage_error(add + " --stages 3", "--stages: must be 1 or 2, not 3");
  expect_usage_error(add + " --unit km", "--unit: must be mm, cm or m, not 'km'");
  expect_usage_error(add + " --id ''", "--id: '' is an invalid subject id");
  expect_usage_error(add + " --up sideways", "--up: 'sideways' is not an axis");
  expect_usage_error("fit " + scan_ + " -o " + q(dir_ / "b.ply") + " --footprint nan",
                     "skinbank fit: --footprint: nan is not a finite number");
  expect_usage_error("reconstitute " + scan_ + " --skin f26 --exaggerate nan -o " + q(dir_ / "r.ply"),
                     "--exaggerate: nan is not a finite number");
  expect_usage_error("reconstitute " + scan_ + " --skin f26 --outside inside -o " + q(dir_ / "r.ply"),
                     "--outside: must be follow or crop, not 'inside'");
  EXPECT_FALSE(std::filesystem::exists(bank_));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "r.ply"));
}

TEST_F(CommandLine, UsageErrorsFoundAfterParsingExitTwoToo) {
  const std::filesystem::path manifest = dir_ / "m.csv";
  std::ofstream(manifest) << "id,scan\n";
  const std::string build = "build " + q(bank_) + " --manifest " + q(manifest);
  for (const std::string bad : {"3/2", "2/2", "1/0", "-1/2", "a/b", "3"})
    expect_usage_error(build + " --shard " + bad, "--shard: '" + bad + "' is not K/N with 0 <= K < N");
  expect_usage_error(build + " --max-memory 8Q", "--max-memory: '8Q' is not a size such as 8G or 512M");
  expect_usage_error("export " + scan_ + " --bases --displacement-map 4 -o " + q(dir_ / "out"),
                     "give one of --bases and --displacement-map");
  expect_usage_error("print " + scan_ + " --all -o " + q(dir_ / "prints"),
                     "give exactly one of --height and --scale");
  // An option of the other mode.
  expect_usage_error("print " + scan_ + " --all --skin f26 --height 60mm -o " + q(dir_ / "prints"),
                     "--skin: does not apply to --all");
  expect_usage_error("print " + scan_ + " --subjects f26 --height 60mm -o " + q(dir_ / "p.stl"),
                     "--subjects: applies only with --all");
  expect_usage_error("augment " + scan_ + " --skin f26 -o " + q(dir_ / "a.ply"),
                     "give either a scan or --manifest");
  expect_usage_error("export " + scan_ + " --bases --subject f26 -o " + q(dir_ / "out"),
                     "--subject: does not apply to --bases");
  expect_usage_error("export " + scan_ + " --displacement-map 64 --frame scan -o " + q(dir_ / "out.png"),
                     "--frame: does not apply to --displacement-map");
  expect_usage_error("regions " + scan_ + " -o " + q(dir_ / "r.json") + " --radius 0",
                     "--radius: must be positive");
  EXPECT_FALSE(std::filesystem::exists(bank_));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "out"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "prints"));
}

TEST_F(CommandLine, AMistypedCommandOrFlagSuggestsTheNearest) {
  expect_usage_error("lst", "skinbank: unknown command 'lst' (did you mean `list`?)");
  expect_usage_error("reconstiute", "(did you mean `reconstitute`?)");
  expect_usage_error("reconstitute " + scan_ + " --skin f26 --exagerate 0.5 -o " + q(dir_ / "r.ply"),
                     "skinbank reconstitute: unknown option --exagerate (did you mean --exaggerate?)");
  expect_usage_error("add " + q(bank_) + " " + scan_ + " --max-ofset 0.1", "(did you mean --max-offset?)");
}

TEST_F(CommandLine, TheOldFlagNamesStillWork) {
  // Each alias is read (a misspelt flag would be the error); the bad --stages then stops the add.
  expect_usage_error(
      "add " + q(bank_) + " " + scan_ + " --tolerance 0.03 --neighbours 8 --neighbour-radius 0.06 --stages 3",
      "--stages: must be 1 or 2, not 3");
  expect_usage_error("add " + q(bank_) + " " + scan_ + " --tolerance 0",
                     "--candidate-tolerance: must be positive, not 0");
  const Outcome help = run("add --help");
  EXPECT_EQ(help.code, 0);
  for (const char* text : {"--candidate-tolerance,--tolerance", "--correction-neighbours,--neighbours",
                           "default 0.02; positive", "1 or 2"})
    EXPECT_NE(help.out.find(text), std::string::npos) << text << " in " << help.out;
}

TEST_F(CommandLine, WithJsonAnErrorIsAlsoJsonOnStdout) {
  const Outcome missing = testing::run_shell(std::string(SKINBANK_EXE) + " list " + q(dir_ / "nothere.h5") +
                                             " --json 2>/dev/null");
  EXPECT_EQ(missing.code, 1);
  const nlohmann::json j = nlohmann::json::parse(missing.out);
  EXPECT_NE(j["error"].get<std::string>().find("no such file"), std::string::npos) << j;
  EXPECT_EQ(j["file"], (dir_ / "nothere.h5").string());
  EXPECT_TRUE(j["option"].is_null());
  const Outcome usage = testing::run_shell(std::string(SKINBANK_EXE) + " add " + q(bank_) + " " + scan_ +
                                           " --max-offset nan --json 2>/dev/null");
  EXPECT_EQ(usage.code, 2);
  EXPECT_EQ(nlohmann::json::parse(usage.out)["option"], "--max-offset");
  EXPECT_EQ(run("list " + q(dir_ / "nothere.h5")).out.find('{'), std::string::npos);  // no JSON unasked
}

//! One f26 bank (the fixture hostile_input_test makes, made once per ctest run).
class CommandLineOnABank : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared_ = new testing::TempDir;
    ASSERT_TRUE(
        testing::shared_fixture("bank-f26-landmarks", shared_->path(), [](const std::filesystem::path& into) {
          return testing::add_scans(
              into / "bank.h5",
              {{"facefuns/f26.ply", "f26 --landmarks-out " + q(into / "f26_landmarks.csv")}});
        }));
  }
  static void TearDownTestSuite() {
    delete shared_;
    shared_ = nullptr;
  }
  static testing::TempDir* shared_;
  std::filesystem::path bank_ = *shared_ / "bank.h5";
  testing::TempDir dir_;
};
testing::TempDir* CommandLineOnABank::shared_ = nullptr;

TEST_F(CommandLineOnABank, ListShowsTheMappedFractionOfWhatTheTemplateCoversAndTheUnit) {
  const Outcome text = run("list " + q(bank_));
  ASSERT_EQ(text.code, 0) << text.out;
  EXPECT_NE(text.out.find("mapped: of covered (all)"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("unit"), std::string::npos) << text.out;
  const Outcome json = run("list " + q(bank_) + " --json");
  ASSERT_EQ(json.code, 0) << json.out;
  const nlohmann::json j = nlohmann::json::parse(json.out);
  ASSERT_TRUE(j.is_object()) << j;  // a top-level object, as every command's
  const nlohmann::json& f26 = j["subjects"][0];
  EXPECT_EQ(f26["id"], "f26");
  const double of_covered = f26["mapped_fraction_of_covered"], of_all = f26["mapped_fraction"];
  EXPECT_DOUBLE_EQ(of_covered, double(f26["mapped_count"]) / double(f26["covered_count"]));
  EXPECT_GT(of_covered, of_all);  // f26's scan reaches past the face the template covers
  char shown[32];
  std::snprintf(shown, sizeof shown, "%.2f%% (", 100.0 * of_covered);
  EXPECT_NE(text.out.find(shown), std::string::npos) << shown << " in " << text.out;
  EXPECT_TRUE(f26["unit"].is_null());
}

TEST_F(CommandLineOnABank, CountsHaveOneNameAcrossCommands) {
  const Outcome r = run("reconstitute " + q(bank_) + " --skin f26 -o " + q(dir_ / "f26.ply") + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json rj = nlohmann::json::parse(r.out);
  const nlohmann::json info = nlohmann::json::parse(run("info " + q(bank_) + " f26 --json").out);
  EXPECT_EQ(rj["vertex_count"], info["vertex_count"]);
  EXPECT_EQ(rj["triangle_count"], info["triangle_count"]);
  EXPECT_FALSE(rj.contains("vertices"));
  EXPECT_FALSE(rj.contains("triangles"));
}

TEST_F(CommandLineOnABank, TheProgressLinesPercentagesMove) {
  // SKINBANK_PROGRESS=1 draws the line as on a terminal; f26's 30204 vertices are one chunk, done
  // faster than the line is redrawn by time.
  const Outcome r =
      testing::run_shell("SKINBANK_PROGRESS=1 " + std::string(SKINBANK_EXE) + " reconstitute " + q(bank_) +
                         " --skin f26 -o " + q(dir_ / "f26.ply") + " 2>&1 >/dev/null");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("reconstituting   0.0%"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reconstituting 100.0% (30204/30204)"), std::string::npos) << r.out;
}

//! What bash completion offers for the words of a command line (the last one being completed).
std::string completions(const std::vector<std::string>& words) {
  std::string line = "source " + q(SKINBANK_COMPLETION) + "; COMP_WORDS=(" + q(SKINBANK_EXE);
  for (const std::string& w : words) line += " " + q(w);
  line += "); COMP_CWORD=" + std::to_string(words.size()) + "; _skinbank; echo \"${COMPREPLY[*]}\"";
  const Outcome r = testing::run_shell("bash -c " + q(line));
  EXPECT_EQ(r.code, 0) << r.out;
  return r.out;
}

TEST_F(CommandLineOnABank, BashCompletesSubjectIdsAndValues) {
  const std::string bank = bank_.string();
  EXPECT_EQ(completions({"reconstitute", bank, "--skin", ""}), "f26\n");
  EXPECT_EQ(completions({"reconstitute", bank, "--center", "f26,f"}), "f26,f26\n");
  EXPECT_EQ(completions({"info", bank, ""}), "f26\n");
  EXPECT_EQ(completions({"reconstitute", bank, "--outside", ""}), "follow crop\n");
  EXPECT_EQ(completions({"add", bank, "scan.ply", "--unit", ""}), "mm cm m\n");
  EXPECT_EQ(completions({"lis"}), "list\n");
}

TEST(CommandLineVersion, NamesTheVersionAndTheLibraries) {
  const Outcome r = run("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out.rfind("skinbank ", 0), 0u) << r.out;
  for (const char* library : {"HDF5 1.", "oneTBB ", "Embree ", "CLI11 ", "nlohmann_json "})
    EXPECT_NE(r.out.find(library), std::string::npos) << library << " in " << r.out;
}

}  // namespace
}  // namespace skinbank

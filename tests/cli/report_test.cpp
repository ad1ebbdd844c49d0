// skinbank report on a bank built from a manifest with a refused row: the page, opened from file:// in
// headless Chromium with no network, shows every subject with its picture and figures, worst fit
// first, filters by its address, and lists the refused row with its reason. Skipped (with a message)
// when Chromium is not installed.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <regex>
#include <sstream>

#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;
using testing::run_shell;

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

//! The page's DOM after its script ran, as headless Chromium prints it (a new empty profile, no
//! network services).
std::string dom_of(const std::string& url, const std::filesystem::path& profile) {
  std::filesystem::create_directories(profile);
  return run_shell(
             "chromium --headless --no-sandbox --disable-gpu --disable-background-networking "
             "--disable-component-update --disable-sync --no-first-run --user-data-dir=" +
             q(profile) + " --dump-dom " + q(url) + " 2>/dev/null")
      .out;
}

TEST(Report, ThePageShowsEverySubjectWorstFirstAndTheRefusedRows) {
  if (run_shell("command -v chromium >/dev/null").code != 0)
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium)";
  testing::TempDir dir;
  {
    std::ofstream m(dir / "scans.csv");
    m << "id,scan\nf26," << testing::data_path("facefuns/f26.ply").string() << "\nm56,"
      << testing::data_path("facefuns/m56.ply").string() << "\nmissing," << (dir / "no_such.ply").string()
      << "\n";
  }
  const Outcome build =
      run_shell(std::string(SKINBANK_EXE) + " build " + q(dir / "bank.h5") + " --manifest " +
                q(dir / "scans.csv") + " --json > " + q(dir / "build.json") + " 2>/dev/null");
  EXPECT_EQ(build.code, 1) << build.out;  // a row failed
  const Outcome report = run("report " + q(dir / "bank.h5") + " -o " + q(dir / "report.html") +
                             " --build-log " + q(dir / "build.json") + " --thumbnail 96");
  ASSERT_EQ(report.code, 0) << report.out;
  const std::string html = text_of(dir / "report.html");
  EXPECT_EQ(html.find("http://"), std::string::npos);  // nothing to fetch: it opens with no network
  EXPECT_EQ(html.find("https://"), std::string::npos);
  for (const char* id : {"f26", "m56"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / "report_files" / (std::string(id) + ".png")));

  const std::string url = "file://" + (dir / "report.html").string();
  const std::string dom = dom_of(url, dir / "profile");
  ASSERT_NE(dom.find("id=\"subject-f26\""), std::string::npos) << dom.substr(0, 2000);
  ASSERT_NE(dom.find("id=\"subject-m56\""), std::string::npos);
  EXPECT_NE(dom.find("src=\"report_files/f26.png\""), std::string::npos);
  EXPECT_NE(dom.find("2 of 2 subjects"), std::string::npos);
  // Worst fit first.
  const auto quality = [&](const char* id) {
    return nlohmann::json::parse(run("info " + q(dir / "bank.h5") + " " + id + " --json").out)["fit_quality"]
        .get<double>();
  };
  const bool f26_worse = quality("f26") < quality("m56");
  EXPECT_EQ(dom.find("subject-f26") < dom.find("subject-m56"), f26_worse);
  // The refused row and its reason.
  const auto refused = dom.find("<tbody id=\"refused\">");
  ASSERT_NE(refused, std::string::npos);
  EXPECT_NE(dom.find("missing", refused), std::string::npos);
  EXPECT_NE(dom.find("no such file", refused), std::string::npos);
  // A filter in the address shows the matching subject only; sorting the other way turns the order.
  const std::string filtered = dom_of(url + "#filter=m56", dir / "profile2");
  EXPECT_NE(filtered.find("id=\"subject-m56\""), std::string::npos);
  EXPECT_EQ(filtered.find("id=\"subject-f26\""), std::string::npos);
  EXPECT_NE(filtered.find("1 of 2 subjects"), std::string::npos);
  const std::string reversed = dom_of(url + "#desc", dir / "profile3");
  EXPECT_EQ(reversed.find("subject-f26") < reversed.find("subject-m56"), !f26_worse);
}

}  // namespace
}  // namespace skinbank

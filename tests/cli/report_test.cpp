// skinbank report on a bank built from a manifest with a refused row: the page, opened from file:// in
// headless Chromium with no network, shows every subject with its picture and figures, worst fit
// first (a subject forced past a failed check at the top, with its warning), filters by its address,
// and lists the refused row with its reason. Skipped (with a message)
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
  // A subject forced past a failed check: f26 with its landmarks mirrored (left and right swapped).
  ASSERT_EQ(run("landmarks " + q(dir / "bank.h5") + " --subject f26 -o " + q(dir / "f26.csv")).code, 0);
  {
    std::ifstream in(dir / "f26.csv");
    std::ofstream out(dir / "mirrored.csv");
    for (std::string line; std::getline(in, line);) {
      for (auto [a, b] : {std::pair{"_right,", "_left,"}, std::pair{"_left,", "_right,"}})
        if (const auto at = line.find(a); at != std::string::npos) {
          line.replace(at, std::string(a).size(), b);
          break;
        }
      out << line << "\n";
    }
  }
  const Outcome forced = run("add " + q(dir / "bank.h5") + " " + q(testing::data_path("facefuns/f26.ply")) +
                             " --id mirror --force --landmarks " + q(dir / "mirrored.csv"));
  ASSERT_EQ(forced.code, 0) << forced.out;
  const Outcome report = run("report " + q(dir / "bank.h5") + " -o " + q(dir / "report.html") +
                             " --build-log " + q(dir / "build.json") + " --thumbnail 96");
  ASSERT_EQ(report.code, 0) << report.out;
  const std::string html = text_of(dir / "report.html");
  EXPECT_EQ(html.find("http://"), std::string::npos);  // nothing to fetch: it opens with no network
  EXPECT_EQ(html.find("https://"), std::string::npos);
  for (const char* id : {"f26", "m56", "mirror"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / "report_files" / (std::string(id) + ".png")));

  const std::string url = "file://" + (dir / "report.html").string();
  const std::string dom = dom_of(url, dir / "profile");
  ASSERT_NE(dom.find("id=\"subject-f26\""), std::string::npos) << dom.substr(0, 2000);
  ASSERT_NE(dom.find("id=\"subject-m56\""), std::string::npos);
  EXPECT_NE(dom.find("src=\"report_files/f26.png\""), std::string::npos);
  EXPECT_NE(dom.find("3 of 3 subjects"), std::string::npos);
  // The forced subject is the worst fit, first, with its warning.
  const auto mirror = dom.find("id=\"subject-mirror\"");
  ASSERT_NE(mirror, std::string::npos);
  EXPECT_LT(mirror, std::min(dom.find("subject-f26"), dom.find("subject-m56")));
  EXPECT_NE(dom.find("forced: stored although its fit failed the quality check", mirror), std::string::npos);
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
  EXPECT_NE(filtered.find("1 of 3 subjects"), std::string::npos);
  const std::string warned = dom_of(url + "#warned", dir / "profile4");
  EXPECT_NE(warned.find("id=\"subject-mirror\""), std::string::npos);
  EXPECT_EQ(warned.find("id=\"subject-m56\""), std::string::npos);
  const std::string reversed = dom_of(url + "#desc", dir / "profile3");
  EXPECT_EQ(reversed.find("subject-f26") < reversed.find("subject-m56"), !f26_worse);
  EXPECT_GT(reversed.find("subject-mirror"), reversed.find("subject-m56"));
}

}  // namespace
}  // namespace skinbank

// The shared bank of 13 real scans (igea and the 12 facefuns faces), each added with automatic
// landmarks as a user adds them: no base model intersects itself unexaggerated, and every subject
// exaggerated by 1 against the center face of all 13 does not intersect itself either.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "compute/domain.h"
#include "compute/self_intersection.h"
#include "store/bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

TEST(ExaggerationSafety, ThirteenRealScansBaseModelsStayFreeOfSelfIntersectionUpToFactorOne) {
  testing::TempDir dir;
  const std::filesystem::path bank_path = dir.path() / "bank.h5";
  std::vector<std::string> ids = {"igea"};
  ASSERT_EQ(run("add " + q(bank_path) + " " + q(testing::data_path("igea.ply")) + " --id igea").code, 0);
  for (const char* face :
       {"f18", "f26", "f36", "f46", "f56", "f66", "m18", "m26", "m36", "m46", "m56", "m66"}) {
    const Outcome r = run("add " + q(bank_path) + " " +
                          q(testing::data_path(std::string("facefuns/") + face + ".ply")) + " --id " + face);
    ASSERT_EQ(r.code, 0) << r.out;
    ids.push_back(face);
  }
  {
    const store::Bank bank = store::Bank::open(bank_path, store::OpenMode::ReadOnly);
    const SubdivisionHierarchy h(bank.read_template().mesh, 1, 0);
    for (const std::string& id : ids)
      EXPECT_EQ(find_self_intersections(bank.base_vertices(id), h.base_faces()).pairs, 0u) << id;
  }
  for (const std::string& id : ids) {
    const Outcome r = run("reconstitute " + q(bank_path) + " --skin " + id +
                          " --exaggerate 1 --outside crop --json -o " + q(dir.path() / (id + "_1.ply")));
    ASSERT_EQ(r.code, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
    EXPECT_EQ(j["largest_safe_exaggeration"].get<double>(), 1.0) << id;
    EXPECT_EQ(r.out.find("intersects itself"), std::string::npos) << id << ": " << r.out;
  }
}

}  // namespace
}  // namespace skinbank

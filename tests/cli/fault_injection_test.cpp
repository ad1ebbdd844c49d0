// Systematic fault injection: add, build, remove, rename, merge --copy and compact run with the k-th
// write, pwrite, fsync, fdatasync, ftruncate, close, open or rename on the bank's folder failing with
// EIO, ENOSPC or EFBIG (tests/fault/fault_shim.c, preloaded). After every failure the bank opens,
// verify passes, it holds exactly the state before the command or the one after it, the command did
// not crash, and the next writer is not blocked by a leftover lock. A command that exits 0 must
// have made its change.
//
// By default a few k per command, spread over its calls (the default suite); with
// SKINBANK_FAULT_SWEEP=all every k, the errno turning with k (scripts/fault-sweep runs that and
// prints the figures docs/bank-format.md records).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "store/bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

namespace fs = std::filesystem;
using testing::Outcome;
using testing::q;
using testing::run;

//! What a bank holds, as (id, source hash): the same scan under another id is another state.
using State = std::set<std::pair<std::string, std::string>>;

State state_of(const fs::path& bank) {
  State s;
  const store::Bank b = store::Bank::open(bank, store::OpenMode::ReadOnly);
  for (const std::string& id : b.list()) s.emplace(id, b.info(id).source_hash);
  return s;
}

//! One edit command on a bank prepared afresh for every run.
struct Case {
  std::string name;
  std::function<void(const fs::path& dir)> prepare;  //!< makes dir/bank.h5 (and what the command reads)
  std::function<std::string(const fs::path& dir)> command;
  State before, after;
};

struct Tally {
  std::size_t runs = 0, injected = 0, failed = 0, succeeded = 0, old_state = 0, new_state = 0, bad = 0;
  std::map<std::string, std::size_t> by_call;  //!< injected calls by name
};

const char* const kErrnos[] = {"EIO", "ENOSPC", "EFBIG"};

class FaultInjection : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared_ = new testing::TempDir;
    ASSERT_TRUE(testing::shared_fixture("bank-f26-then-f36", shared_->path(), [](const fs::path& into) {
      if (!testing::add_scans(into / "f26.h5", {{"facefuns/f26.ply", "f26"}})) return false;
      fs::copy_file(into / "f26.h5", into / "f26_f36.h5");
      return testing::add_scans(into / "f26_f36.h5", {{"facefuns/f36.ply", "f36"}});
    }));
    // f36 alone (merge --copy brings it into the f26 bank).
    fs::copy_file(*shared_ / "f26_f36.h5", *shared_ / "f36.h5");
    const Outcome r = run("remove " + q(*shared_ / "f36.h5") + " f26");
    ASSERT_EQ(r.code, 0) << r.out;
    // f36's landmarks as the bank holds them, given to add and build: the fit then skips the face
    // detector, which is most of an add's time (the sweep runs one add per call).
    const Outcome info = run("info " + q(*shared_ / "f26_f36.h5") + " f36 --json");
    ASSERT_EQ(info.code, 0) << info.out;
    std::ofstream landmarks(*shared_ / "f36_landmarks.csv");
    landmarks.precision(9);
    landmarks << "name,x,y,z\n";
    const nlohmann::json points = nlohmann::json::parse(info.out)["landmarks"];
    for (auto p = points.begin(); p != points.end(); ++p)
      landmarks << p.key() << "," << (*p)[0].get<double>() << "," << (*p)[1].get<double>() << ","
                << (*p)[2].get<double>() << "\n";
    landmarks.close();
    f26_ = new State(state_of(*shared_ / "f26.h5"));
    both_ = new State(state_of(*shared_ / "f26_f36.h5"));
    f36_ = new State(state_of(*shared_ / "f36.h5"));
  }
  static void TearDownTestSuite() {
    delete f26_;
    delete both_;
    delete f36_;
    delete shared_;
  }

  static bool full_sweep() {
    const char* v = std::getenv("SKINBANK_FAULT_SWEEP");
    return v && std::string(v) == "all";
  }

  //! The command under the shim: calls on `dir` counted, the k-th failing (k = 0: none).
  static Outcome run_injected(const fs::path& dir, const std::string& command, unsigned long k,
                              const char* err, const fs::path& log) {
    const char* asan = std::getenv("ASAN_OPTIONS");
    // The shim is preloaded ahead of a sanitizer's runtime, which would otherwise refuse to start.
    const std::string asan_options =
        std::string(asan ? asan : "") + (asan && *asan ? ":" : "") + "verify_asan_link_order=0";
    return testing::run_shell("env LD_PRELOAD=" + q(SKINBANK_FAULT_SHIM) + " SKINBANK_FAULT_DIR=" + q(dir) +
                              " SKINBANK_FAULT_AT=" + std::to_string(k) + " SKINBANK_FAULT_ERRNO=" + err +
                              " SKINBANK_FAULT_LOG=" + q(log) + " ASAN_OPTIONS=" + q(asan_options) + " " +
                              SKINBANK_EXE + " " + command + " 2>&1");
  }

  //! "calls N" and "injected K name" from the shim's log.
  static std::pair<unsigned long, std::string> read_log(const fs::path& log) {
    std::ifstream in(log);
    std::string word, name;
    unsigned long calls = 0, at = 0;
    while (in >> word) {
      if (word == "calls") in >> calls;
      if (word == "injected") in >> at >> name;
    }
    return {calls, name};
  }

  //! Runs the case with the calls `ks` failing in turn and checks the bank after each.
  void sweep(const Case& c, std::size_t samples) {
    const fs::path dir = work_ / c.name;
    const auto fresh = [&] {
      fs::remove_all(dir);
      fs::create_directories(dir);
      c.prepare(dir);
    };
    fresh();
    const Outcome clean = run_injected(dir, c.command(dir), 0, "EIO", work_ / "count.log");
    ASSERT_EQ(clean.code, 0) << c.name << " without a fault: " << clean.out;
    ASSERT_EQ(state_of(dir / "bank.h5"), c.after) << c.name;
    const unsigned long calls = read_log(work_ / "count.log").first;
    ASSERT_GT(calls, 0u) << c.name << ": no call on the bank's folder was counted (shim not active?)";
    std::vector<unsigned long> ks;
    if (full_sweep() || samples >= calls) {
      for (unsigned long k = 1; k <= calls; ++k) ks.push_back(k);
    } else {
      // Spread evenly over the run: the middles of `samples` equal stretches of its calls.
      for (std::size_t j = 0; j < samples; ++j) ks.push_back(1 + (calls - 1) * (2 * j + 1) / (2 * samples));
    }
    Tally t;
    for (const unsigned long k : ks) {
      fresh();
      const char* err = kErrnos[k % 3];
      const fs::path log = work_ / "run.log";
      fs::remove(log);
      const Outcome r = run_injected(dir, c.command(dir), k, err, log);
      const auto [counted, name] = read_log(log);
      const std::string what = c.name + " with call " + std::to_string(k) + " of " + std::to_string(calls) +
                               " (" + (name.empty() ? "none" : name) + ") failing with " + err;
      ++t.runs;
      if (!name.empty()) ++t.injected, ++t.by_call[name];
      bool bad = false;
      if (r.code != 0 && r.code != 1) {
        ADD_FAILURE() << what << ": exit " << r.code << " (a crash?)\n" << r.out;
        bad = true;
      }
      (r.code == 0 ? t.succeeded : t.failed)++;
      const Outcome v = run("verify " + q(dir / "bank.h5"));
      if (v.code != 0) {
        ADD_FAILURE() << what << ": verify fails afterwards\n" << r.out << "\n" << v.out;
        bad = true;
      } else {
        const State s = state_of(dir / "bank.h5");
        if (s == c.after) {
          ++t.new_state;
        } else if (s == c.before) {
          ++t.old_state;
          if (r.code == 0 && c.before != c.after) {
            ADD_FAILURE() << what << ": exit 0, but the bank holds the state before the command\n" << r.out;
            bad = true;
          }
        } else {
          ADD_FAILURE() << what << ": the bank holds neither the state before nor the one after\n" << r.out;
          bad = true;
        }
      }
      try {
        store::WriteLock::acquire(dir / "bank.h5");  // the next writer is not blocked
      } catch (const std::exception& e) {
        ADD_FAILURE() << what << ": the next writer is refused: " << e.what();
        bad = true;
      }
      if (bad) ++t.bad;
    }
    std::ostringstream calls_text;
    for (const auto& [n, count] : t.by_call) calls_text << " " << n << " " << count;
    // The figures of the sweep, one line per command (scripts/fault-sweep collects them).
    std::printf(
        "fault-sweep %s: calls %lu, runs %zu, injected %zu (%s ), failed %zu, succeeded %zu, old %zu, "
        "new %zu, old-or-new %zu/%zu, bad %zu\n",
        c.name.c_str(), calls, t.runs, t.injected, calls_text.str().c_str(), t.failed, t.succeeded,
        t.old_state, t.new_state, t.old_state + t.new_state, t.runs, t.bad);
    EXPECT_EQ(t.bad, 0u);
    EXPECT_EQ(t.old_state + t.new_state, t.runs);
  }

  static Case remove_case() {
    return {"remove", [](const fs::path& d) { fs::copy_file(*shared_ / "f26_f36.h5", d / "bank.h5"); },
            [](const fs::path& d) { return "remove " + q(d / "bank.h5") + " f36"; }, *both_, *f26_};
  }
  static Case rename_case() {
    State renamed;
    for (const auto& [id, hash] : *f26_) renamed.emplace("g26", hash);
    return {"rename", [](const fs::path& d) { fs::copy_file(*shared_ / "f26.h5", d / "bank.h5"); },
            [](const fs::path& d) { return "rename " + q(d / "bank.h5") + " f26 g26"; }, *f26_, renamed};
  }
  static Case merge_case() {
    return {
        "merge-copy",
        [](const fs::path& d) {
          fs::copy_file(*shared_ / "f26.h5", d / "bank.h5");
          fs::copy_file(*shared_ / "f36.h5", d / "other.h5");
        },
        [](const fs::path& d) { return "merge " + q(d / "bank.h5") + " " + q(d / "other.h5") + " --copy"; },
        *f26_, *both_};
  }
  static Case compact_case() {
    return {"compact",
            [](const fs::path& d) {
              fs::copy_file(*shared_ / "f26_f36.h5", d / "bank.h5");
              run("remove " + q(d / "bank.h5") + " f36");  // space for compact to give back
            },
            [](const fs::path& d) { return "compact " + q(d / "bank.h5"); }, *f26_, *f26_};
  }
  static Case add_case() {
    State added = *f26_;
    for (const auto& [id, hash] : *both_)
      if (id == "f36") added.emplace(id, hash);
    return {"add", [](const fs::path& d) { fs::copy_file(*shared_ / "f26.h5", d / "bank.h5"); },
            [](const fs::path& d) {
              return "add " + q(d / "bank.h5") + " " + q(testing::data_path("facefuns/f36.ply")) +
                     " --id f36 --landmarks " + q(*shared_ / "f36_landmarks.csv");
            },
            *f26_, added};
  }
  static Case build_case() {
    Case c = add_case();
    c.name = "build";
    c.prepare = [](const fs::path& d) {
      fs::copy_file(*shared_ / "f26.h5", d / "bank.h5");
      std::ofstream(d / "scans.csv") << "id,scan,landmarks\nf36,"
                                     << testing::data_path("facefuns/f36.ply").string() << ","
                                     << (*shared_ / "f36_landmarks.csv").string() << "\n";
    };
    c.command = [](const fs::path& d) {
      return "build " + q(d / "bank.h5") + " --manifest " + q(d / "scans.csv");
    };
    return c;
  }

  static testing::TempDir* shared_;
  static State *f26_, *both_, *f36_;
  testing::TempDir work_;
};
testing::TempDir* FaultInjection::shared_ = nullptr;
State* FaultInjection::f26_ = nullptr;
State* FaultInjection::both_ = nullptr;
State* FaultInjection::f36_ = nullptr;

TEST_F(FaultInjection, RemoveLeavesTheOldOrTheNewBank) { sweep(remove_case(), 4); }
TEST_F(FaultInjection, RenameLeavesTheOldOrTheNewBank) { sweep(rename_case(), 4); }
TEST_F(FaultInjection, MergeCopyLeavesTheOldOrTheNewBank) { sweep(merge_case(), 4); }
TEST_F(FaultInjection, CompactLeavesTheOldOrTheNewBank) { sweep(compact_case(), 4); }
// A fit each run: the fewest samples here, every call in the full sweep.
TEST_F(FaultInjection, AddLeavesTheOldOrTheNewBank) { sweep(add_case(), 1); }
TEST_F(FaultInjection, BuildLeavesTheOldOrTheNewBank) { sweep(build_case(), 1); }

}  // namespace
}  // namespace skinbank

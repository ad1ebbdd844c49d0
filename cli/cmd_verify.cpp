// skinbank verify: reads a whole bank and checks it (store/verify.h), then reconstitutes every
// subject that passed on its own base model, through the same code as `skinbank reconstitute`, and
// checks that this yields exactly the scan's recorded vertex count, all finite. Exit 0 only when everything holds; otherwise one line per problem,
// naming the subject and the dataset, and exit 1.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <iomanip>
#include <set>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/reconstitute_job.h"
#include "store/bank.h"
#include "store/verify.h"
#include "stream/mesh_writer.h"

namespace skinbank::cli {
namespace {

//! What the round trip of one subject produced.
struct RoundTrip {
  std::uint64_t vertices = 0, finite = 0;
};

//! The mesh writer of verify's round trip: keeps nothing, counts the vertices it is given and how
//! many of them are finite.
class CountingWriter final : public stream::MeshWriter {
 public:
  explicit CountingWriter(RoundTrip& out) : out_(out) {}
  void write_vertices(std::span<const Vec3f> vertices) override {
    out_.vertices += vertices.size();
    for (const Vec3f& p : vertices) out_.finite += is_finite(p);
  }
  void write_triangles(std::span<const Tri>) override {}
  void finish() override {}

 private:
  RoundTrip& out_;
};

//! Reconstitutes subject id on its own base model exactly as `skinbank reconstitute --skin id` does
//! (one- or two-stage, unmapped vertices by detail correction when the subject has correction data,
//! parts outside the template following the base), writing nothing. \throw on any read error.
RoundTrip round_trip(const std::filesystem::path& bank, const std::string& id) {
  ReconstituteOptions o;
  o.bank = bank;
  o.skin = id;
  RoundTrip r;
  reconstitute(o, [&](std::uint64_t, std::uint64_t) { return std::make_unique<CountingWriter>(r); });
  return r;
}

struct Options {
  std::filesystem::path bank;
  bool json = false;
  int threads = 0;
};

void run_verify(const Options& o) {
  ThreadLimit limit(o.threads);
  store::VerifyReport report;
  {
    Progress progress("verifying " + o.bank.filename().string(), 0);
    report = store::verify_bank(o.bank);
  }

  // Round trip of every subject whose stored data passed (a damaged one would only repeat its
  // problems here).
  std::uint64_t reconstituted = 0;
  std::vector<std::string> forced;  // subjects stored past a failed fit-quality check
  if (report.problems.empty() || std::all_of(report.problems.begin(), report.problems.end(),
                                             [](const store::VerifyProblem& p) { return !p.subject.empty(); })) {
    std::set<std::string> damaged;
    for (const auto& p : report.problems) damaged.insert(p.subject);
    try {
      const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
      for (const std::string& id : bank.list()) {
        if (damaged.count(id)) continue;
        const std::string object = "/subjects/" + id;
        try {
          const store::SubjectInfo info = bank.info(id);
          if (info.forced) {
            std::ostringstream q;
            q << std::setprecision(2) << info.fit_quality;
            report.notes.push_back("subject '" + id + "' was stored with --force past a failed fit-quality check (fit quality " +
                                   q.str() + "): its base model may not sit on the face");
            forced.push_back(id);
          }
          const RoundTrip r = round_trip(o.bank, id);
          if (r.vertices != info.vertex_count || r.finite != info.vertex_count)
            report.problems.push_back({id, object,
                                       "reconstitutes " + std::to_string(r.finite) + " finite vertices, the scan had " +
                                           std::to_string(info.vertex_count) + " (attribute vertex_count)"});
          else
            ++reconstituted;
        } catch (const std::exception& e) {
          report.problems.push_back({id, object, std::string("reconstitution failed: ") + e.what()});
        }
      }
    } catch (const std::exception& e) {
      report.problems.push_back({"", "/", e.what()});
    }
  }

  if (o.json) {
    nlohmann::json problems = nlohmann::json::array();
    for (const auto& p : report.problems)
      problems.push_back({{"subject", p.subject}, {"dataset", p.dataset}, {"problem", p.message}});
    say(nlohmann::json{{"bank", o.bank.string()},
                       {"ok", report.ok()},
                       {"subjects", report.subjects},
                       {"subjects_reconstituted", reconstituted},
                       {"datasets_read", report.datasets},
                       {"bytes_read", report.bytes},
                       {"problems", problems},
                       {"notes", report.notes},
                       {"forced", forced}}
            .dump(2));
  } else {
    for (const auto& p : report.problems) say(o.bank.string() + ": " + store::format_problem(p));
    for (const auto& n : report.notes) say(o.bank.string() + ": note: " + n);
    if (report.ok())
      say(o.bank.string() + ": ok: " + std::to_string(report.subjects) + " subjects (" +
          std::to_string(reconstituted) + " reconstituted to their vertex counts), " +
          std::to_string(report.datasets) + " datasets, " + std::to_string(report.bytes) +
          " bytes read, every checksum and range check passed");
  }
  if (!report.ok())
    throw StoreError(o.bank.string() + ": " + std::to_string(report.problems.size()) +
                     (report.problems.size() == 1 ? " problem" : " problems") + " found");
}

}  // namespace

void register_verify(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "verify", "Read a whole bank and check it: layout version, every checksum, value ranges, counts, and "
                "that each subject reconstitutes its scan's vertex count");
  cmd->add_option("bank", o->bank, "Bank file")->required();
  cmd->add_flag("--json", o->json, "Print the report as JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("verify", [&] { run_verify(*o); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli

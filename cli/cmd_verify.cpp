// skinbank verify: reads a whole bank and checks it (store/verify.h), then reconstitutes every
// subject that passed on its own base model and checks that this yields exactly the scan's recorded
// vertex count, all finite. Exit 0 only when everything holds; otherwise one line per problem,
// naming the subject and the dataset, and exit 1.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <set>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/subject_frames.h"
#include "compute/domain.h"
#include "compute/reconstitution.h"
#include "store/bank.h"
#include "store/verify.h"

namespace skinbank::cli {
namespace {

//! Reconstitutes subject id on its own base (the round trip) without writing anything and returns
//! how many of its vertices come out finite: mapped ones through the domain, unmapped ones at their
//! stored position. \throw on any read error.
std::uint64_t reconstituted_vertices(const store::Bank& bank, const store::TemplateRecord& tmpl,
                                     const std::string& id, Progress& progress) {
  store::SubjectReader skin = bank.open_subject(id);
  const store::SubjectInfo& info = skin.info();
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info.base_loop_levels), int(info.domain_levels));
  const FramedBase own = framed_base(bank, id);
  if (own.base.size() != hierarchy.base_vertex_count())
    throw StoreError("base/vertices has " + std::to_string(own.base.size()) + " rows, the template after " +
                     std::to_string(info.base_loop_levels) + " Loop steps has " +
                     std::to_string(hierarchy.base_vertex_count()) + " vertices");
  const Reconstitutor rec(hierarchy.domain(own.base), 1.0, SimilarityTransform{});
  constexpr std::size_t kChunk = 1 << 16;
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> out;
  std::uint64_t finite = 0;
  for (std::uint64_t first = 0; first < info.vertex_count; first += kChunk) {
    tuples.resize(std::min<std::uint64_t>(kChunk, info.vertex_count - first));
    out.assign(tuples.size(), Vec3f{NAN, NAN, NAN});
    skin.read_skin(first, tuples);
    rec.evaluate(tuples, out);
    for (std::size_t i = 0; i < tuples.size(); ++i) finite += tuples[i].mapped() && is_finite(out[i]);
    progress.advance(tuples.size());
  }
  std::vector<std::uint32_t> index(kChunk);
  std::vector<Vec3f> position(kChunk);
  for (std::uint64_t first = 0; first < skin.unmapped_count(); first += kChunk) {
    const std::size_t n = std::size_t(std::min<std::uint64_t>(kChunk, skin.unmapped_count() - first));
    skin.read_unmapped(first, std::span(index).first(n), std::span(position).first(n));
    for (std::size_t i = 0; i < n; ++i) finite += is_finite(rec.place_unmapped(position[i]));
  }
  return finite;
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
  if (report.problems.empty() || std::all_of(report.problems.begin(), report.problems.end(),
                                             [](const store::VerifyProblem& p) { return !p.subject.empty(); })) {
    std::set<std::string> damaged;
    for (const auto& p : report.problems) damaged.insert(p.subject);
    try {
      const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
      const store::TemplateRecord tmpl = bank.read_template();
      for (const std::string& id : bank.list()) {
        if (damaged.count(id)) continue;
        const std::string object = "/subjects/" + id;
        try {
          const store::SubjectInfo info = bank.info(id);
          Progress progress("reconstituting " + id, info.vertex_count);
          const std::uint64_t n = reconstituted_vertices(bank, tmpl, id, progress);
          if (n != info.vertex_count)
            report.problems.push_back({id, object,
                                       "reconstitutes " + std::to_string(n) + " finite vertices, the scan had " +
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
                       {"notes", report.notes}}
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

// The verify operation: the bank's own checks, then a round trip of every subject that passed.
#include "pipeline/verify.h"

#include <algorithm>
#include <iomanip>
#include <memory>
#include <set>
#include <sstream>

#include "pipeline/reconstitute.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"

namespace skinbank::pipeline {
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
RoundTrip round_trip(const std::filesystem::path& bank, const std::string& id, Progress& progress) {
  ReconstituteOptions o;
  o.bank = bank;
  o.skin = id;
  RoundTrip r;
  reconstitute(
      o,
      [&](std::uint64_t, std::uint64_t, const stream::AttributeLayout&) {
        return std::make_unique<CountingWriter>(r);
      },
      progress);
  return r;
}

}  // namespace

VerifyResult verify(const std::filesystem::path& bank_path, Progress& progress) {
  VerifyResult result;
  store::VerifyReport& report = result.report;
  std::uint64_t& reconstituted = result.reconstituted;
  const std::string name = bank_path.filename().string();
  progress.set_label("verifying " + name);
  store::VerifyOptions options;
  options.on_subject = [&](const std::string& id) {
    progress.set_label("verifying " + name + ": subject '" + id + "'");
  };
  report = store::verify_bank(bank_path, options);

  // Round trip of every subject whose stored data passed (a damaged one would only repeat its
  // problems here).
  if (report.problems.empty() ||
      std::all_of(report.problems.begin(), report.problems.end(),
                  [](const store::VerifyProblem& p) { return !p.subject.empty(); })) {
    std::set<std::string> damaged;
    for (const auto& p : report.problems) damaged.insert(p.subject);
    try {
      const store::Bank bank = store::Bank::open(bank_path, store::OpenMode::ReadOnly);
      for (const std::string& id : bank.list()) {
        if (damaged.count(id)) continue;
        const std::string object = "/subjects/" + id;
        try {
          progress.set_label("verifying " + name + ": reconstituting '" + id + "'");
          const store::SubjectInfo info = bank.info(id);
          if (info.forced) {
            std::ostringstream q;
            q << std::setprecision(2) << info.fit_quality;
            report.notes.push_back("subject '" + id +
                                   "' was stored with `force` past a failed fit-quality check (fit quality " +
                                   q.str() + "): its base model may not sit on the face");
            result.forced.push_back(id);
          }
          const RoundTrip r = round_trip(bank_path, id, progress);
          if (r.vertices != info.vertex_count || r.finite != info.vertex_count)
            report.problems.push_back({id, object,
                                       "reconstitutes " + std::to_string(r.finite) +
                                           " finite vertices, the scan had " +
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

  return result;
}

}  // namespace skinbank::pipeline

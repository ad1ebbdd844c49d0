// exaggeration_safety: how far each subject of a bank can be exaggerated before its base model
// intersects itself, and where its unexaggerated base already does.
// For every subject (or the ones given): the fit figures stored with it, the triangle pairs of its base
// model that intersect at factor 0 (with the template faces they come from and the template vertices of
// those faces), and the largest factor in [0, --max] whose exaggeration against the bank's center face
// has no new intersection (compute/self_intersection.h, the bisection `reconstitute --exaggerate` uses).
//
//   exaggeration_safety bank.h5 [--subjects a,b] [--center a,b] [--max 3] [--json]
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <set>
#include <string>

#include "compute/domain.h"
#include "compute/loop_subdivision.h"
#include "compute/reconstitution.h"
#include "compute/self_intersection.h"
#include "pipeline/detail/subject_frames.h"
#include "pipeline/option_table.h"
#include "store/bank.h"

int main(int argc, char** argv) {
  using namespace skinbank;
  CLI::App app{"Self-intersections of a bank's base models, unexaggerated and exaggerated"};
  std::string bank_path, subjects, center_ids;
  double max_factor = 3;
  bool json = false;
  app.add_option("bank", bank_path, "Skin bank (HDF5)")->required()->check(CLI::ExistingFile);
  app.add_option("--subjects", subjects, "Subjects to test, comma-separated (default: all)");
  app.add_option("--center", center_ids, "Subjects of the center face, comma-separated (default: all)");
  app.add_option("--max", max_factor, "Largest factor tried (3)")->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "One JSON object per subject instead of a table");
  CLI11_PARSE(app, argc, argv);
  try {
    const store::Bank bank = store::Bank::open(bank_path, store::OpenMode::ReadOnly);
    const store::TemplateRecord tmpl = bank.read_template();
    std::vector<std::string> ids = pipeline::split_list(subjects);
    if (ids.empty()) ids = bank.list();
    const std::vector<Vec3d> center = pipeline::bank_center_face(bank, pipeline::split_list(center_ids));
    if (!json)
      std::printf("%-8s %10s %10s %8s %10s %11s  %s\n", "subject", "fit_rms", "fit_max", "mapped",
                  "base_pairs", "largest_safe", "template faces of the base pairs (their vertices)");
    for (const std::string& id : ids) {
      const store::SubjectInfo info = bank.info(id);
      const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info.base_loop_levels), 0);
      const FramedBase subject = pipeline::framed_base(bank, id);
      const std::vector<Tri>& faces = hierarchy.base_faces();
      const SelfIntersections own = find_self_intersections(subject.base, faces, 1u << 20);
      std::set<std::uint32_t> template_faces;
      for (const auto& [a, b] : own.examples) {
        template_faces.insert(ancestor_face(a, int(info.base_loop_levels)));
        template_faces.insert(ancestor_face(b, int(info.base_loop_levels)));
      }
      const SafeFactor safe =
          largest_safe_factor([&](double f) { return exaggerate(subject, center, f); }, faces, max_factor);
      // Where the exaggeration first meets itself: the pairs just past the largest safe factor that the
      // unexaggerated base does not have.
      std::set<std::uint32_t> first_faces;
      if (!safe.requested_ok) {
        const double past = std::min(max_factor, safe.largest_safe + 2e-3 * max_factor);
        const std::set<std::pair<std::uint32_t, std::uint32_t>> before(own.examples.begin(),
                                                                       own.examples.end());
        for (const auto& pair :
             find_self_intersections(exaggerate(subject, center, past), faces, 1u << 20).examples)
          if (!before.count(pair)) {
            first_faces.insert(ancestor_face(pair.first, int(info.base_loop_levels)));
            first_faces.insert(ancestor_face(pair.second, int(info.base_loop_levels)));
          }
      }
      const double mapped = info.vertex_count ? double(info.mapped_count) / double(info.vertex_count) : 0.0;
      const auto describe = [&](const std::set<std::uint32_t>& set, std::string& text, nlohmann::json& j) {
        j = nlohmann::json::array();
        for (const std::uint32_t f : set) {
          const Tri& t = tmpl.mesh.faces[f];
          text += std::to_string(f) + "(" + std::to_string(t[0]) + "," + std::to_string(t[1]) + "," +
                  std::to_string(t[2]) + ") ";
          j.push_back({{"face", f}, {"vertices", {t[0], t[1], t[2]}}});
        }
      };
      std::string where, first_where;
      nlohmann::json jf, jfirst;
      describe(template_faces, where, jf);
      describe(first_faces, first_where, jfirst);
      if (json) {
        std::cout << nlohmann::json{{"subject", id},
                                    {"fit_rms", info.fit_rms},
                                    {"fit_max", info.fit_max},
                                    {"mapped_fraction", mapped},
                                    {"base_pairs", own.pairs},
                                    {"template_faces", jf},
                                    {"largest_safe", safe.largest_safe},
                                    {"first_intersecting_template_faces", jfirst},
                                    {"max", max_factor}}
                         .dump()
                  << "\n";
      } else {
        std::printf("%-8s %10.3e %10.3e %8.4f %10llu %11.3f%s  %s\n", id.c_str(), info.fit_rms, info.fit_max,
                    mapped, static_cast<unsigned long long>(own.pairs), safe.largest_safe,
                    safe.requested_ok ? "+" : " ", where.c_str());
        if (!first_faces.empty()) std::printf("%-8s first beyond it: %s\n", "", first_where.c_str());
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "exaggeration_safety: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

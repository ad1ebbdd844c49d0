// reconstruction_check: the evidence figures of complete reconstruction for one output.
//
//   reconstruction_check SCAN OUT BANK SUBJECT [SHAPE]
//
// Prints one JSON object: vertices and faces of OUT against SCAN, the subject's mapped fraction and
// hole / outside counts, the error of OUT against SCAN (relative to SCAN's bounding-box diagonal) on
// the mapped, hole and outside vertices (max and RMS; meaningful for a round trip), and the largest
// ratio of an edge's length in OUT to its length in SCAN (spikes; meaningful when OUT has SCAN's
// connectivity), over all edges and over the edges with an unmapped end (what detail correction and
// the outside field decide). For a transfer onto SHAPE's base the original lengths are scaled by the
// frames' scale ratio, and the largest scale-normalized edge ratio between the two base models is
// printed as well (a transfer stretches the scan where the other base model is stretched). Holds both
// meshes whole: a measuring tool, not part of the pipeline.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "store/bank.h"
#include "stream/mesh_reader.h"

int main(int argc, char** argv) {
  using namespace skinbank;
  if (argc != 5 && argc != 6) {
    std::fprintf(stderr, "usage: reconstruction_check SCAN OUT BANK SUBJECT [SHAPE]\n");
    return 2;
  }
  try {
    const Mesh scan = stream::read_mesh(argv[1]), out = stream::read_mesh(argv[2]);
    const store::Bank bank = store::Bank::open(argv[3], store::OpenMode::ReadOnly);
    store::SubjectReader skin = bank.open_subject(argv[4]);
    const std::uint64_t nv = skin.info().vertex_count;
    if (nv != scan.vertices.size()) throw InvalidInput("the subject's vertex count differs from the scan's");
    // 0 mapped, 1 hole (covered, unmapped), 2 outside.
    std::vector<std::uint8_t> kind(nv, 0);
    std::vector<SkinTuple> tuples(nv);
    skin.read_skin(0, tuples);
    std::vector<std::uint32_t> index(skin.unmapped_count());
    std::vector<Vec3f> position(index.size());
    skin.read_unmapped(0, index, position);
    const std::optional<store::CorrectionRecord> c = skin.read_correction();
    nlohmann::json j_pre;
    for (std::size_t k = 0; k < index.size(); ++k) kind[index[k]] = (!c || c->unmapped_covered[k]) ? 1 : 2;
    double scale = 1;
    if (argc == 6) {
      const store::SubjectInfo shape = bank.info(argv[5]);
      scale = shape.to_scan.scale / skin.info().to_scan.scale;
      const std::vector<Vec3f> a = skin.base_vertices(), b = bank.base_vertices(argv[5]);
      double stretch = 0;
      for (const Tri& t : skin.base_faces())
        for (int k = 0; k < 3; ++k)
          stretch = std::max(stretch,
                             norm(b[t[k]] - b[t[(k + 1) % 3]]) / (scale * norm(a[t[k]] - a[t[(k + 1) % 3]])));
      j_pre["base_edge_stretch_max"] = stretch;
      j_pre["scale"] = scale;
    }
    Box3f box;
    for (const Vec3f& p : scan.vertices) box.add(p);
    const double diag = box.diagonal();
    nlohmann::json j = j_pre;
    j["vertices"] = {out.vertices.size(), scan.vertices.size()};
    j["faces"] = {out.faces.size(), scan.faces.size()};
    j["mapped_fraction"] = double(skin.info().mapped_count) / double(nv);
    std::uint64_t counts[3] = {0, 0, 0};
    for (std::uint8_t k : kind) ++counts[k];
    j["mapped"] = counts[0];
    j["holes"] = counts[1];
    j["outside"] = counts[2];
    if (out.vertices.size() == nv) {
      double max[3] = {0, 0, 0}, sum2[3] = {0, 0, 0}, moved = 0;
      for (std::uint64_t i = 0; i < nv; ++i) {
        const double e = norm(Vec3d(out.vertices[i]) - Vec3d(scan.vertices[i])) / diag;
        max[kind[i]] = std::max(max[kind[i]], e);
        sum2[kind[i]] += e * e;
        moved = std::max(moved, e);
      }
      const char* names[3] = {"mapped", "holes", "outside"};
      for (int k = 0; k < 3; ++k)
        if (counts[k]) {
          j[std::string(names[k]) + "_error_max"] = max[k];
          j[std::string(names[k]) + "_error_rms"] = std::sqrt(sum2[k] / double(counts[k]));
        }
      if (counts[1] + counts[2]) {
        j["unmapped_error_max"] = std::max(max[1], max[2]);
        j["unmapped_error_rms"] = std::sqrt((sum2[1] + sum2[2]) / double(counts[1] + counts[2]));
      }
      j["moved_max"] = moved;
      if (out.faces == scan.faces) {
        // A transfer is in the other subject's frame (other units): ratios are also given over their
        // median, which is the frames' scale ratio.
        std::vector<float> ratios;
        double worst = 0, worst_unmapped = 0;
        std::uint64_t over5 = 0;
        std::uint32_t worst_a = 0, worst_b = 0;
        for (const Tri& t : scan.faces)
          for (int k = 0; k < 3; ++k) {
            const double before = scale * norm(scan.vertices[t[k]] - scan.vertices[t[(k + 1) % 3]]);
            const double after = norm(out.vertices[t[k]] - out.vertices[t[(k + 1) % 3]]);
            if (!(before > 0)) continue;
            ratios.push_back(float(after / before));
            over5 += after > 5 * before;
            if (kind[t[k]] || kind[t[(k + 1) % 3]]) worst_unmapped = std::max(worst_unmapped, after / before);
            if (after / before > worst) {
              worst = after / before;
              worst_a = t[k];
              worst_b = t[(k + 1) % 3];
            }
          }
        const char* kinds[3] = {"mapped", "hole", "outside"};
        j["worst_edge"] = {worst_a, worst_b, kinds[kind[worst_a]], kinds[kind[worst_b]],
                           norm(scan.vertices[worst_a] - scan.vertices[worst_b]) / diag};
        std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
        const double median = ratios[ratios.size() / 2];
        j["worst_edge_ratio"] = worst;
        j["worst_edge_ratio_unmapped"] = worst_unmapped;
        j["edges_over_5x"] = over5;
        j["median_edge_ratio"] = median;
        j["worst_edge_ratio_over_median"] = worst / median;
      }
    }
    std::printf("%s\n", j.dump().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reconstruction_check: %s\n", e.what());
    return 1;
  }
}

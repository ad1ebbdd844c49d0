// displacement_vs_skin: how well a displacement map in the template's texture layout reconstructs a
// scan, against its 3D skin (the seeds' claim, paper 000 section 1: one value per texel cannot hold
// what folds over the base or is finer than a texel).
//
//   displacement_vs_skin BANK SUBJECT SCAN [--sizes 1024,2048,4096,8192] [--template OBJ]
//                        [--heat-dir DIR] [--maps-dir DIR]
//
// Every mapped scan vertex is rebuilt twice on the subject's own domain: from its skin tuple
// (I, u, v, d), and from the map (the same foot (I, u, v), d sampled bilinearly at the foot's texture
// coordinate from the 16-bit map as written to PNG, offset along the interpolated normal). Both are
// compared with the vertex's position in SCAN (the file that was added). The map is given every
// advantage: each vertex is sampled at its own exact foot, so the only losses are the map's (texel
// size, one value per texel where the scan folds, 16-bit steps). Unmapped vertices are placed by
// detail correction in either case and are left out. Prints one JSON object per size and a Markdown
// table; with --heat-dir, the per-vertex error of each map (float32, NaN for unmapped vertices, in
// SCAN's vertex order) for `skinbank render SCAN --heat FILE`. Holds the scan whole: a measuring
// tool, not part of the pipeline.
#include <tbb/parallel_for.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "compute/reconstitution.h"
#include "pipeline/displacement.h"
#include "pipeline/fit.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "stream/png_writer.h"

namespace {

using namespace skinbank;

struct Stats {
  double rms = 0, p99 = 0, max = 0;
};

// Over the finite entries of e.
Stats stats_of(const std::vector<float>& e) {
  std::vector<float> v;
  v.reserve(e.size());
  double sum = 0;
  for (float x : e)
    if (std::isfinite(x)) {
      v.push_back(x);
      sum += double(x) * x;
    }
  Stats s;
  if (v.empty()) return s;
  s.rms = std::sqrt(sum / double(v.size()));
  const std::size_t k = std::min(v.size() - 1, std::size_t(0.99 * double(v.size())));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  s.p99 = v[k];
  s.max = *std::max_element(v.begin(), v.end());
  return s;
}

nlohmann::json stats_json(const Stats& s, double diagonal) {
  return {{"rms", s.rms},
          {"p99", s.p99},
          {"max", s.max},
          {"rms_of_diagonal", s.rms / diagonal},
          {"p99_of_diagonal", s.p99 / diagonal},
          {"max_of_diagonal", s.max / diagonal}};
}

std::string sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2e", v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Displacement maps against 3D skin: reconstruction error on a banked scan"};
  std::string bank_path, subject, scan_path, sizes_text = "1024,2048,4096,8192", heat_dir, maps_dir;
  std::filesystem::path template_obj;
  app.add_option("bank", bank_path, "Skin bank")->required()->check(CLI::ExistingFile);
  app.add_option("subject", subject, "Subject id (one-stage)")->required();
  app.add_option("scan", scan_path, "The scan file the subject was added from")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--sizes", sizes_text, "Map sizes, comma-separated (1024,2048,4096,8192)");
  app.add_option("--template", template_obj, "The bank's template OBJ (default: the data folder's)");
  app.add_option("--heat-dir", heat_dir, "Write per-vertex errors as float32 files here");
  app.add_option("--maps-dir", maps_dir, "Keep the 16-bit PNG maps here (default: a temporary file each)");
  CLI11_PARSE(app, argc, argv);
  try {
    const auto start = std::chrono::steady_clock::now();
    const store::Bank bank = store::Bank::open(bank_path, store::OpenMode::ReadOnly);
    const store::TemplateRecord tmpl = bank.read_template();
    if (template_obj.empty()) template_obj = pipeline::find_template().mesh;
    const std::vector<TexCoord> template_uv = pipeline::bank_template_texcoords(tmpl, template_obj);
    const pipeline::SkinTexture skin = pipeline::read_skin_texture(bank, subject, template_uv);
    const std::size_t nv = skin.tuples.size();

    std::vector<Vec3f> original(nv);
    {
      auto reader = stream::MeshReader::open(scan_path);
      if (reader->info().vertex_count != nv)
        throw InvalidInput(scan_path + " has " + std::to_string(reader->info().vertex_count) +
                           " vertices, the subject " + std::to_string(nv));
      std::size_t done = 0;
      while (done < nv) {
        const std::size_t got = reader->read_vertices(std::span<Vec3f>(original).subspan(done));
        if (got == 0) throw FormatError(scan_path, "fewer vertices than declared");
        done += got;
      }
    }
    Box3f box;
    for (const Vec3f& p : original) box.add(p);
    const double diagonal = box.diagonal();
    std::uint64_t mapped = 0;
    for (const SkinTuple& t : skin.tuples) mapped += t.mapped();

    // From the skin: the bank's own reconstitution of the mapped vertices.
    std::vector<float> skin_error(nv, std::numeric_limits<float>::quiet_NaN());
    {
      const Reconstitutor rec(skin.domain, 1.0, SimilarityTransform{});
      std::vector<Vec3f> out(nv);
      rec.evaluate(skin.tuples, out);
      tbb::parallel_for(std::size_t(0), nv, [&](std::size_t i) {
        if (skin.tuples[i].mapped()) skin_error[i] = norm(out[i] - original[i]);
      });
    }
    const Stats skin_stats = stats_of(skin_error);

    nlohmann::json result;
    result["subject"] = subject;
    result["scan"] = std::filesystem::path(scan_path).filename().string();
    result["vertices"] = nv;
    result["mapped"] = mapped;
    result["triangles"] = bank.info(subject).triangle_count;
    result["diagonal"] = diagonal;
    result["skin"] = stats_json(skin_stats, diagonal);
    nlohmann::json maps = nlohmann::json::array();
    std::ostringstream table;
    table << "| input | map | RMS | p99 | max | RMS / diag | p99 / diag | max / diag | covered texels |\n"
          << "|---|---|---|---|---|---|---|---|---|\n"
          << "| " << result["scan"].get<std::string>() << " | 3D skin | " << sci(skin_stats.rms) << " | "
          << sci(skin_stats.p99) << " | " << sci(skin_stats.max) << " | " << sci(skin_stats.rms / diagonal)
          << " | " << sci(skin_stats.p99 / diagonal) << " | " << sci(skin_stats.max / diagonal) << " | |\n";
    std::stringstream list(sizes_text);
    for (std::string item; std::getline(list, item, ',');) {
      const std::uint32_t size = std::uint32_t(std::stoul(item));
      const DisplacementMap baked = pipeline::bake_displacement(bank, subject, skin, size);
      // What a user gets: the 16-bit PNG, read back.
      const std::string stem = std::filesystem::path(scan_path).stem().string() + "_" + std::to_string(size);
      const std::filesystem::path png =
          (maps_dir.empty() ? std::filesystem::temp_directory_path() : std::filesystem::path(maps_dir)) /
          (stem + (maps_dir.empty() ? ".displacement-tmp.png" : ".png"));
      QuantizedMap q = quantize(baked);
      stream::write_png_gray16(png, q.size, q.size, q.values);
      const stream::Gray16Image image = stream::read_png_gray16(png);
      if (maps_dir.empty()) std::filesystem::remove(png);
      if (image.gray != q.values) throw Error("the PNG did not read back as written");
      const DisplacementMap map = dequantize(q);
      std::vector<float> error(nv, std::numeric_limits<float>::quiet_NaN()), float_error = error;
      tbb::parallel_for(std::size_t(0), nv, [&](std::size_t i) {
        const SkinTuple& t = skin.tuples[i];
        if (!t.mapped()) return;
        const auto at = [&](const DisplacementMap& m) {
          const float d = m.sample(skin.uv[i][0], skin.uv[i][1]);
          const Vec3d p = evaluate_tuple(skin.domain, t.triangle, t.u, t.v, std::isnan(d) ? 0.0 : double(d));
          return float(norm(p - Vec3d(original[i])));
        };
        error[i] = at(map);
        float_error[i] = at(baked);
      });
      const Stats s = stats_of(error), f = stats_of(float_error);
      nlohmann::json m;
      m["size"] = size;
      m["covered_texels"] = baked.covered;
      m["texel_of_diagonal"] = 1.0 / double(size);
      m["map_16bit"] = stats_json(s, diagonal);
      m["map_float"] = stats_json(f, diagonal);
      m["quantization_step"] = q.scale;
      maps.push_back(m);
      table << "| " << result["scan"].get<std::string>() << " | " << size << " x " << size << " | "
            << sci(s.rms) << " | " << sci(s.p99) << " | " << sci(s.max) << " | " << sci(s.rms / diagonal)
            << " | " << sci(s.p99 / diagonal) << " | " << sci(s.max / diagonal) << " | " << baked.covered
            << " |\n";
      if (!heat_dir.empty()) {
        std::ofstream out(std::filesystem::path(heat_dir) / (stem + "_error.f32"), std::ios::binary);
        out.write(reinterpret_cast<const char*>(error.data()), std::streamsize(error.size() * sizeof(float)));
      }
      std::fprintf(stderr, "%s: %u done\n", result["scan"].get<std::string>().c_str(), size);
    }
    result["maps"] = maps;
    result["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%s\n%s", result.dump(2).c_str(), table.str().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "displacement_vs_skin: %s\n", e.what());
    return 1;
  }
  return 0;
}

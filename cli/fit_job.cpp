#include "cli/fit_job.h"

#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>
#include <set>

#include "cli/read_ahead.h"
#include "compute/template_fairing.h"
#include "compute/vertex_clustering.h"
#include "stream/mesh_reader.h"

namespace skinbank::cli {

std::filesystem::path default_data_dir() {
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) return env;
  return SKINBANK_DEFAULT_DATA;
}

store::TemplateRecord load_template(const std::filesystem::path& mesh, const std::filesystem::path& landmarks) {
  store::TemplateRecord t;
  t.mesh = stream::read_mesh(mesh);
  t.source = mesh.filename().string();
  for (const stream::NamedVertex& nv : stream::read_template_landmarks(landmarks)) {
    if (nv.vertex >= t.mesh.vertices.size())
      throw FormatError(landmarks.string(), "feature point '" + nv.name + "' names vertex " +
                                                std::to_string(nv.vertex) + " but the template has " +
                                                std::to_string(t.mesh.vertices.size()) + " vertices");
    t.landmark_names.push_back(nv.name);
    t.landmark_vertices.push_back(nv.vertex);
  }
  if (t.landmark_names.size() < 6)
    throw FormatError(landmarks.string(), "at least 6 template feature points are needed");
  // Folds of the template (a closed mouth's curled inner lips) are faired before anything is fitted
  // to it; the bank stores the template as fitted.
  fair_template_folds(t.mesh);
  return t;
}

Vec3f parse_axis(const std::string& text, const char* option) {
  static const std::map<std::string, Vec3f> named = {
      {"+x", {1, 0, 0}}, {"x", {1, 0, 0}}, {"-x", {-1, 0, 0}}, {"+y", {0, 1, 0}}, {"y", {0, 1, 0}},
      {"-y", {0, -1, 0}}, {"+z", {0, 0, 1}}, {"z", {0, 0, 1}}, {"-z", {0, 0, -1}}};
  if (auto it = named.find(text); it != named.end()) return it->second;
  Vec3f v;
  if (std::sscanf(text.c_str(), "%f,%f,%f", &v.x, &v.y, &v.z) == 3 && is_finite(v) && squared_norm(v) > 0)
    return normalized(v);
  throw InvalidInput(std::string(option) + ": '" + text + "' is not an axis (use +x, -y, z or x,y,z)");
}

std::uint64_t auto_proxy_triangles(std::uint64_t triangles) {
  return std::clamp<std::uint64_t>(triangles / 8, 100'000, 250'000);
}

void add_fit_options(CLI::App& cmd, FitJobOptions& o) {
  cmd.add_option("--landmarks", o.landmarks, "Scan feature points: CSV name,x,y,z or MeshLab .pp (default: automatic)")
      ->check(CLI::ExistingFile);
  cmd.add_option("--landmarks-out", o.landmarks_out, "Write the landmarks used as CSV (to check or correct them)");
  cmd.add_option("--up", o.up, "Scan up axis for automatic landmarks (+y)");
  cmd.add_option("--front", o.front, "Direction the scan's face looks to, for automatic landmarks (+z)");
  cmd.add_option("--projection", o.projection, "Refinement: normal (along vertex normals) or cylindrical")
      ->check(CLI::IsMember({"normal", "cylindrical"}));
  cmd.add_option("--max-projection", o.fit.max_projection,
                 "Largest refinement move, relative to the fitted template's diagonal (0.04)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--proxy-triangles", o.proxy_triangles,
                 "Size of the scan proxy that refinement casts rays against (default: an eighth of the scan's "
                 "triangles, between 100000 and 250000; a scan of at most this many is used as is)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--normal-agreement", o.fit.min_normal_agreement,
                 "Minimum |cos| between base normal and hit triangle normal (0.5)")
      ->check(CLI::Range(0.0, 1.0));
  cmd.add_option("--footprint", o.fit.footprint,
                 "Refinement footprint radius in base edge lengths: each base vertex moves to a robust local "
                 "quadratic fit of the scan under it, so scan lines and spikes stay out of the base (2; 0 = the "
                 "single ray, base vertices exactly on the scan)")
      ->check(CLI::NonNegativeNumber);
}

FitJobResult run_fit(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy, FitJobOptions o,
                     Progress* progress) {
  FitJobResult r;
  o.fit.projection = o.projection == "cylindrical" ? Projection::Cylindrical : Projection::Normal;
  o.auto_landmarks.up = parse_axis(o.up, "--up");
  o.auto_landmarks.front = parse_axis(o.front, "--front");

  // Refinement casts rays against a proxy of the scan, never the scan itself: one streaming pass gives
  // the bounds and counts, a second feeds the out-of-core vertex clustering (Lindstrom 2000). A scan of
  // at most proxy_triangles triangles is its own proxy, exactly.
  Mesh proxy;
  {
    auto reader = stream::MeshReader::open(o.scan);
    const std::uint64_t nv = reader->info().vertex_count;
    if (nv == 0) throw FormatError(o.scan.string(), "the scan has no vertices");
    if (progress) progress->set_label("reading scan (bounds)");
    std::uint64_t nt = 0;
    {  // the buffers of this pass are freed before the clustering's
      std::vector<Vec3f> vbuf(1 << 16);
      std::uint64_t done = 0;
      while (std::size_t n = reader->read_vertices(vbuf)) {
        for (std::size_t i = 0; i < n; ++i) r.scan_box.add(vbuf[i]);
        done += n;
      }
      if (done != nv) throw FormatError(o.scan.string(), "fewer vertices than the header declares");
      std::vector<Tri> tbuf;
      while (true) {
        tbuf.clear();
        const std::size_t n = reader->read_triangles(tbuf, 1 << 16);
        if (n == 0) break;
        nt += n;
      }
    }
    if (nt == 0) throw FormatError(o.scan.string(), "the scan has no triangles");
    r.scan_vertices = nv;
    r.scan_triangles = nt;
    if (progress) progress->set_label("simplifying scan into the refinement proxy");
    const std::uint64_t target = o.proxy_triangles > 0 ? o.proxy_triangles : auto_proxy_triangles(nt);
    VertexClustering clustering(r.scan_box, nv, nt, ClusteringOptions{target});
    reader->rewind_vertices();
    reader->rewind_triangles();
    // Parsing the next chunk overlaps clustering this one.
    read_ahead<std::vector<Vec3f>>(
        [&](std::vector<Vec3f>& chunk) {
          chunk.resize(std::size_t(1) << 14);
          chunk.resize(reader->read_vertices(chunk));
          return !chunk.empty();
        },
        [&](const std::vector<Vec3f>& chunk) { clustering.add_vertices(chunk); });
    read_ahead<std::vector<Tri>>(
        [&](std::vector<Tri>& chunk) { return reader->read_triangles(chunk, std::size_t(1) << 14) > 0; },
        [&](const std::vector<Tri>& chunk) { clustering.add_triangles(chunk); });
    proxy = clustering.extract();
    r.proxy_triangles = proxy.faces.size();
  }
  r.scan_diagonal = r.scan_box.diagonal();
  trim_heap();  // the clustering's buffers
  if (progress) progress->set_label("building proxy BVH");
  // Refinement casts about a hundred thousand rays: a fast (medium-quality) build.
  const TriangleScene scene(proxy.vertices, proxy.faces, TriangleScene::Build::Medium);

  FeatureMatch matches;
  if (o.landmarks) {
    std::map<std::string, std::uint32_t> by_name;
    for (std::size_t i = 0; i < tmpl.landmark_names.size(); ++i) by_name[tmpl.landmark_names[i]] = tmpl.landmark_vertices[i];
    for (const stream::NamedPoint& p : stream::read_landmarks(*o.landmarks)) {
      auto it = by_name.find(p.name);
      if (it == by_name.end())
        throw InvalidInput(o.landmarks->string() + ": landmark '" + p.name +
                           "' is not a feature point of the template (" + tmpl.source + ")");
      matches.template_vertices.push_back(it->second);
      matches.scan_points.push_back(p.position);
      r.landmarks_used.push_back(p);
    }
    if (matches.template_vertices.size() < 6)
      throw InvalidInput(o.landmarks->string() + ": " + std::to_string(matches.template_vertices.size()) +
                         " landmarks match the template's feature points; at least 6 are needed");
  } else {
    if (progress) progress->set_label("estimating landmarks (ICP)");
    const AutoLandmarks a = estimate_landmarks(tmpl.mesh, tmpl.landmark_vertices, proxy.vertices, scene, o.auto_landmarks);
    r.automatic = true;
    matches.template_vertices = tmpl.landmark_vertices;
    matches.scan_points = a.points;
    for (std::size_t i = 0; i < a.points.size(); ++i) r.landmarks_used.push_back({tmpl.landmark_names[i], a.points[i]});
    r.parameters["auto_landmarks"] = {{"icp_iterations", a.iterations}, {"icp_rms", a.icp_rms}};
  }
  if (o.landmarks_out) stream::write_landmarks_csv(*o.landmarks_out, r.landmarks_used);

  if (progress) progress->set_label("fitting base model");
  r.fit = fit_base_model(tmpl.mesh, matches, hierarchy, scene, o.fit);
  r.distances = distances_to_scan(r.fit.base, scene);

  r.parameters["landmarks"] = o.landmarks ? o.landmarks->filename().string() : std::string("automatic");
  r.parameters["up"] = o.up;
  r.parameters["front"] = o.front;
  r.parameters["projection"] = o.projection;
  r.parameters["max_projection"] = o.fit.max_projection;
  r.parameters["normal_agreement"] = o.fit.min_normal_agreement;
  r.parameters["footprint"] = o.fit.footprint;
  r.parameters["rbf_kernel"] = "multiquadric";
  r.parameters["base_levels"] = hierarchy.base_levels();
  r.parameters["proxy_triangles"] = r.proxy_triangles;
  r.parameters["refined_vertices"] = r.fit.projected;
  r.parameters["kept_rbf_vertices"] = r.fit.kept;
  r.parameters["unfolded_vertices"] = r.fit.unfolded;  // stepped back by the fold guard (of the kept ones)
  // Moving keeps the buffers the scene points into alive until the scene is gone.
  if (o.keep_proxy) r.proxy = std::move(proxy);
  return r;
}

}  // namespace skinbank::cli

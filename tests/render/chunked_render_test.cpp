// Rendering a mesh from chunks of its triangles ("a mesh too large for memory is rendered
// from its chunks"): the chunked picture must be the whole-mesh picture, on real data (the Stanford
// bunny) and on a scene where occlusion crosses chunks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>

#include "compute/render/renderer.h"
#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"
#include "tests/render/test_meshes.h"

namespace skinbank::render {
namespace {

using testing::make_sphere;
using testing::merge;

// Renders `m` from chunks of `chunk` triangles, in file order.
std::vector<Image> render_in_chunks(const Mesh& m, std::size_t chunk, std::span<const RenderOptions> options,
                                    std::size_t* chunks_seen = nullptr) {
  auto shared = std::make_shared<SceneVertices>(m.vertices);
  for (std::size_t first = 0; first < m.faces.size(); first += chunk)
    shared->add_faces(std::span<const Tri>(m.faces).subspan(first, std::min(chunk, m.faces.size() - first)));
  shared->finish();
  std::size_t seen = 0;
  const ChunkSource source = [&](const ChunkVisitor& visit) {
    for (std::size_t first = 0; first < m.faces.size(); first += chunk) {
      const auto end = m.faces.begin() + std::ptrdiff_t(std::min(first + chunk, m.faces.size()));
      const RenderScene part(shared, std::vector<Tri>(m.faces.begin() + std::ptrdiff_t(first), end));
      visit(part);
      ++seen;
    }
  };
  auto images = render_chunked(*shared, source, options);
  if (chunks_seen) *chunks_seen = seen;
  return images;
}

// Pixels where some channel differs by more than `tolerance` levels.
std::size_t differing_pixels(const Image& a, const Image& b, int tolerance = 1) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    bool differs = false;
    for (int c = 0; c < 4; ++c)
      differs = differs || std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c])) > tolerance;
    n += differs;
  }
  return n;
}

std::size_t covered_pixels(const Image& im) {
  std::size_t n = 0;
  for (std::size_t i = 3; i < im.rgba.size(); i += 4) n += im.rgba[i] > 0;
  return n;
}

Mesh read_bunny() {
  auto reader = stream::MeshReader::open(testing::data_path("stanford-bunny.obj"));
  Mesh m;
  m.vertices.resize(reader->info().vertex_count);
  std::size_t done = 0;
  while (done < m.vertices.size()) done += reader->read_vertices(std::span<Vec3f>(m.vertices).subspan(done));
  while (reader->read_triangles(m.faces, 1 << 16) > 0) {
  }
  return m;
}

TEST(ChunkedRender, BunnyFromSevenChunksEqualsTheWholeMeshPicture) {
  const Mesh bunny = read_bunny();
  ASSERT_GT(bunny.faces.size(), 60000u);
  std::vector<RenderOptions> views(2);
  views[0].view = named_view("front");
  views[1].view = named_view("three-quarter");
  for (auto& o : views) o.width = o.height = 320;
  const std::size_t chunk = bunny.faces.size() / 7 + 1;
  std::size_t seen = 0;
  const auto chunked = render_in_chunks(bunny, chunk, views, &seen);
  EXPECT_EQ(seen, 7u);
  const RenderScene whole(bunny.vertices, bunny.faces);
  for (std::size_t k = 0; k < views.size(); ++k) {
    const Image reference = render(whole, views[k]);
    ASSERT_GT(covered_pixels(reference), 320u * 320u / 10);
    // Only samples whose nearest hits in two chunks tie exactly may differ: none or a handful.
    EXPECT_LE(differing_pixels(reference, chunked[k]), 5u) << views[k].view.name;
  }
}

TEST(RenderScene, CompactBvhIsSmallerAndMeetsTheSameSurface) {
  const Mesh bunny = read_bunny();
  const RenderScene fast(bunny.vertices, bunny.faces);
  const RenderScene compact(bunny.vertices, bunny.faces, SceneOptions{.compact = true});
  ASSERT_GT(fast.bvh_bytes(), 0u);
  EXPECT_LT(compact.bvh_bytes(), fast.bvh_bytes() * 9 / 10);
  // Rays through a grid over the bunny from three sides: the same hits, at the same depth, up to
  // float rounding where a ray meets a triangle edge (then the neighbour may answer).
  const Box3f& box = fast.bounds();
  const float diagonal = box.diagonal();
  const Vec3f middle = box.center();
  std::size_t hits = 0, other_triangle = 0, other_depth = 0, missed_by_one = 0;
  for (const Vec3f& d : {Vec3f{0, 0, -1}, Vec3f{1, 0, 0}, Vec3f{0, -1, 0}}) {
    const Vec3f a = std::abs(d.x) > 0 ? Vec3f{0, 1, 0} : Vec3f{1, 0, 0};
    const Vec3f b = cross(d, a);
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j < 200; ++j) {
        const Vec3f o = middle - d * diagonal + a * (diagonal * (float(i) / 199 - 0.5f)) +
                        b * (diagonal * (float(j) / 199 - 0.5f));
        SurfaceHit h1, h2;
        const bool f1 = fast.intersect(o, d, 0, 2 * diagonal, h1),
                   f2 = compact.intersect(o, d, 0, 2 * diagonal, h2);
        if (f1 != f2) {
          ++missed_by_one;
          continue;
        }
        if (!f1) continue;
        ++hits;
        other_triangle += h1.triangle != h2.triangle;
        other_depth += !(std::abs(h1.t - h2.t) <= 1e-5f * diagonal);
      }
  }
  ASSERT_GT(hits, 20000u);
  EXPECT_LE(missed_by_one, hits / 10000);
  EXPECT_LE(other_triangle, hits / 1000);
  EXPECT_LE(other_depth, hits / 10000);
}

// The batched intersect() casts Embree ray packets: every ray must meet what it meets cast alone.
// Batches of parallel grid rays (a picture's tiles, coherent), of rays in scattered directions from
// scattered points (incoherent), a last packet only partly filled, and invalid rays among valid ones.
TEST(RenderScene, RayPacketsMeetWhatSingleRaysMeet) {
  const Mesh bunny = read_bunny();
  const RenderScene scene(bunny.vertices, bunny.faces);
  const Box3f& box = scene.bounds();
  const float diagonal = box.diagonal();
  const Vec3f middle = box.center();
  std::vector<Ray> coherent, scattered;
  for (const Vec3f& d : {Vec3f{0, 0, -1}, normalized(Vec3f{1, 0.3f, -0.2f}), Vec3f{0, -1, 0}}) {
    const Vec3f a = normalized(cross(d, std::abs(d.y) > 0.9f ? Vec3f{1, 0, 0} : Vec3f{0, 1, 0}));
    const Vec3f b = cross(d, a);
    for (int i = 0; i < 150; ++i)
      for (int j = 0; j < 151; ++j)
        coherent.push_back({middle - d * diagonal + a * (diagonal * (float(i) / 149 - 0.5f)) +
                                b * (diagonal * (float(j) / 150 - 0.5f)),
                            d, 0.f, 2 * diagonal});
  }
  std::uint32_t state = 12345;
  auto random = [&state] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / 16777216.f - 0.5f;
  };
  for (int k = 0; k < 20001; ++k) {
    const Vec3f o = middle + Vec3f{random(), random(), random()} * diagonal;
    const Vec3f d = normalized(Vec3f{random(), random(), random()} + Vec3f{0, 0, 1e-3f});
    scattered.push_back({o, d, k % 7 == 0 ? 0.01f * diagonal : 0.f, k % 5 == 0 ? 0.2f * diagonal : diagonal});
  }
  scattered[3].origin.x = NAN;
  scattered[4].t_far = NAN;
  scattered[5].direction = {1e30f, 0, 0};
  for (const auto* rays : {&coherent, &scattered}) {
    std::vector<SurfaceHit> hits(rays->size());
    std::vector<std::uint8_t> met(rays->size(), 2);
    scene.intersect(*rays, hits, met, rays == &coherent);
    std::size_t hit_count = 0, differing = 0;
    for (std::size_t i = 0; i < rays->size(); ++i) {
      const Ray& r = (*rays)[i];
      SurfaceHit alone;
      const bool found = scene.intersect(r.origin, r.direction, r.t_near, r.t_far, alone);
      ASSERT_EQ(met[i], found ? 1 : 0) << "ray " << i;
      if (!found) continue;
      ++hit_count;
      differing += hits[i].triangle != alone.triangle || hits[i].t != alone.t || hits[i].u != alone.u ||
                   hits[i].v != alone.v;
    }
    EXPECT_GT(hit_count, rays->size() / 10);
    EXPECT_EQ(differing, 0u) << (rays == &coherent ? "grid rays" : "scattered rays");
  }
  EXPECT_EQ(scattered.size() % 16, 1u);  // the last packet holds one ray
}

TEST(ChunkedRender, OcclusionAcrossChunksHidesTheFarSphere) {
  // The near sphere's faces come last, so the far sphere is drawn first and must be overwritten.
  const Mesh far = make_sphere({0, 0, -3}, 1.f, 32, 64);
  const Mesh near = make_sphere({0.5f, 0, 0}, 1.f, 32, 64);
  const Mesh both = merge(far, near);
  RenderOptions o;
  o.width = o.height = 200;
  o.heat.colour_bar = true;
  std::vector<float> values(both.vertices.size());
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = both.vertices[i].x;
  o.heat.values = values;
  o.landmarks = {{"far-centre", {0, 0, -2}}, {"near-front", {0.5f, 0, 1}}};
  const RenderScene whole(both.vertices, both.faces);
  const Image reference = render(whole, o);
  const auto chunked = render_in_chunks(both, far.faces.size(), std::span(&o, 1));
  EXPECT_LE(differing_pixels(reference, chunked[0]), 2u);
}

TEST(ChunkedRender, RejectsChunksOnOtherVerticesAndNoChunks) {
  const Mesh m = make_sphere({0, 0, 0}, 1.f, 8, 16);
  auto shared = std::make_shared<SceneVertices>(m.vertices);
  shared->add_faces(m.faces);
  shared->finish();
  auto other = std::make_shared<SceneVertices>(m.vertices);
  other->add_faces(m.faces);
  other->finish();
  RenderOptions o;
  o.width = o.height = 32;
  const ChunkSource wrong = [&](const ChunkVisitor& visit) { visit(RenderScene(other, m.faces)); };
  EXPECT_THROW(render_chunked(*shared, wrong, std::span(&o, 1)), InvalidInput);
  const ChunkSource none = [](const ChunkVisitor&) {};
  EXPECT_THROW(render_chunked(*shared, none, std::span(&o, 1)), InvalidInput);
}

TEST(SceneVertices, NamesTheBadFaceCountedOverAllPiecesAndRefusesUnfinishedUse) {
  const Mesh m = make_sphere({0, 0, 0}, 1.f, 8, 16);
  auto shared = std::make_shared<SceneVertices>(m.vertices);
  EXPECT_THROW(RenderScene(shared, m.faces), InvalidInput);  // not finished
  shared->add_faces(std::span<const Tri>(m.faces).first(10));
  const std::vector<Tri> bad{{0, 1, std::uint32_t(m.vertices.size())}};
  try {
    shared->add_faces(bad);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("face 10 "), std::string::npos) << e.what();
  }
  shared->finish();
  EXPECT_THROW(shared->add_faces(std::span<const Tri>(m.faces).first(1)), InvalidInput);
  EXPECT_THROW(RenderScene(shared, bad), InvalidInput);
  EXPECT_THROW(SceneVertices(std::vector<Vec3f>{{0, 0, 0}, {NAN, 0, 0}}), InvalidInput);
}

}  // namespace
}  // namespace skinbank::render

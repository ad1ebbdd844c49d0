// The known per-subject datasets of a bank and what must hold of each (docs/bank-format.md), for
// the verification (store/verify.h).
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <set>

#include "core/json_text.h"
#include "store/bank.h"
#include "store/detail/attributes.h"
#include "store/detail/bank_internal.h"
#include "store/detail/hdf5_handles.h"
#include "store/detail/verifier.h"

namespace skinbank::store::detail {

std::size_t element_size(Element e) { return e == Element::U8 ? 1 : e == Element::U64 ? 8 : 4; }
hid_t memory_type(Element e) {
  switch (e) {
    case Element::U8:
      return H5T_NATIVE_UINT8;
    case Element::U32:
      return H5T_NATIVE_UINT32;
    case Element::U64:
      return H5T_NATIVE_UINT64;
    case Element::F32:
      return H5T_NATIVE_FLOAT;
  }
  return H5T_NATIVE_UINT8;
}
const char* element_name(Element e) {
  switch (e) {
    case Element::U8:
      return "uint8";
    case Element::U32:
      return "uint32";
    case Element::U64:
      return "uint64";
    case Element::F32:
      return "float32";
  }
  return "?";
}

namespace {

std::int64_t rows_vertex_count(const SubjectFacts& f) {
  return f.info_ok ? std::int64_t(f.info.vertex_count) : -1;
}
std::int64_t rows_unmapped(const SubjectFacts& f) {
  return f.info_ok ? std::int64_t(f.info.vertex_count - f.info.mapped_count) : -1;
}
std::int64_t rows_triangles(const SubjectFacts& f) {
  return f.info_ok ? std::int64_t(f.info.triangle_count) : -1;
}
std::int64_t rows_any(const SubjectFacts&) { return -1; }
std::int64_t rows_base_faces(const SubjectFacts& f) {
  // The base model has the template's connectivity after base_loop_levels Loop steps (4x each).
  if (!f.info_ok || f.template_faces == 0 || f.info.base_loop_levels > 12) return -1;
  return std::int64_t(f.template_faces << (2 * f.info.base_loop_levels));
}

void check_finite_rows(const Block& b, DatasetProblems& p, const std::vector<bool>* only_mapped_of) {
  const float* v = b.as<float>();
  for (std::size_t i = 0; i < b.rows; ++i) {
    const std::uint64_t row = b.first + i;
    if (only_mapped_of && (row >= only_mapped_of->size() || (*only_mapped_of)[row])) continue;
    for (int c = 0; c < b.cols; ++c)
      if (!std::isfinite(v[i * std::size_t(b.cols) + std::size_t(c)])) {
        p.row(row, "value " + std::to_string(c) + " is not finite");
        break;
      }
  }
}

void check_indices_below(const Block& b, std::uint64_t limit, const char* what, DatasetProblems& p) {
  const std::uint32_t* v = b.as<std::uint32_t>();
  for (std::size_t i = 0; i < b.rows; ++i)
    for (int c = 0; c < b.cols; ++c) {
      const std::uint32_t x = v[i * std::size_t(b.cols) + std::size_t(c)];
      if (x >= limit) {
        p.row(b.first + i,
              "index " + std::to_string(x) + " is not below the " + std::to_string(limit) + " " + what);
        break;
      }
    }
}

void no_finish(SubjectFacts&, std::uint64_t, bool, DatasetProblems&) {}
//! For datasets whose values are the scan's as given (its attributes): rows and chunks are checked only.
void no_check(SubjectFacts&, const Block&, DatasetProblems&) {}

//! Finite values in every row (positions, and the uvd of correction centers, which are all mapped).
void check_all_finite(SubjectFacts&, const Block& b, DatasetProblems& p) { check_finite_rows(b, p, nullptr); }

//! The domain a scope's tuples are on, for messages.
std::string skin_domain_name(const SubjectFacts& f) {
  return f.two_stage ? "the simplified model's domain's" : "the domain's";
}

// --- two_stage/ (optional): the simplified model and its tuples on the base model's domain -------

std::int64_t rows_simplified(const SubjectFacts& f) {
  return f.simplified_vertices_ok ? std::int64_t(f.simplified_vertices) : -1;
}

//! Finite positions, gathered into a bounding box (the domain's diagonal bounds the offsets).
template <Box3f SubjectFacts::*box>
void check_finite_positions(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  check_finite_rows(b, p, nullptr);
  const float* v = b.as<float>();
  for (std::size_t i = 0; i < b.rows; ++i) {
    const Vec3f q{v[3 * i], v[3 * i + 1], v[3 * i + 2]};
    if (is_finite(q)) (f.*box).add(q);
  }
}

void finish_simplified_vertices(SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems&) {
  f.simplified_vertices = rows;
  f.simplified_vertices_ok = complete;
}

void check_simplified_faces(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  if (f.simplified_vertices_ok)
    check_indices_below(b, f.simplified_vertices, "simplified vertices (two_stage/vertices)", p);
}

void finish_simplified_faces(SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems& p) {
  if (rows == 0 && complete) p.add("the simplified model has no faces");
  // The subject's skin is on the simplified model's domain: its faces * 4^levels triangles.
  if (complete && f.two_stage_levels_ok) f.domain_triangles = rows << (2 * f.two_stage_levels);
}

void check_simplified_triangle(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  const std::uint32_t* t = b.as<std::uint32_t>();
  if (f.simplified_unmapped.size() < b.first + b.rows) f.simplified_unmapped.resize(b.first + b.rows, false);
  for (std::size_t i = 0; i < b.rows; ++i) {
    const std::uint64_t row = b.first + i;
    if (t[i] == SkinTuple::kUnmapped) {
      f.simplified_unmapped[row] = true;
      ++f.simplified_unmapped_count;
    } else if (f.base_domain_triangles > 0 && t[i] >= f.base_domain_triangles) {
      p.row(row, "base-domain triangle " + std::to_string(t[i]) + " is not below the base model's domain's " +
                     std::to_string(f.base_domain_triangles) + " triangles");
    }
  }
}

void finish_simplified_triangle(SubjectFacts& f, std::uint64_t, bool complete, DatasetProblems&) {
  f.simplified_unmapped_known = complete;
}

void check_simplified_uvd(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  // Unmapped simplified vertices hold no tuple (placed by the simplified model's detail correction).
  check_finite_rows(b, p, f.simplified_unmapped_known ? &f.simplified_unmapped : nullptr);
}

// --- correction/ and two_stage/correction/ (optional): detail correction ------------------------
// The conditions are those SubjectReader::read_correction and read_two_stage check (bank.cpp's
// correction_problem), reported per row.

template <int S>
std::int64_t scope_vertices(const SubjectFacts& f) {
  if constexpr (S == kScanCorrection) return f.info_ok ? std::int64_t(f.info.vertex_count) : -1;
  return rows_simplified(f);
}
template <int S>
const char* scope_vertices_name() {
  return S == kScanCorrection ? "scan vertices (vertex_count)" : "simplified vertices (two_stage/vertices)";
}
//! Rows of unmapped_*: the unmapped scan vertices (K = vertex_count - mapped_count, also the rows of
//! unmapped/*), or the simplified vertices two_stage/triangle leaves unmapped.
template <int S>
std::int64_t rows_scope_unmapped(const SubjectFacts& f) {
  if constexpr (S == kScanCorrection) return rows_unmapped(f);
  return f.simplified_unmapped_known ? std::int64_t(f.simplified_unmapped_count) : -1;
}
template <int S>
std::int64_t rows_centers(const SubjectFacts& f) {
  const CorrectionFacts& c = f.correction[S];
  return c.centers_ok ? std::int64_t(c.centers) : -1;
}

template <int S>
void check_center_vertex(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  CorrectionFacts& c = f.correction[S];
  const std::int64_t limit = scope_vertices<S>(f);
  const std::uint32_t* v = b.as<std::uint32_t>();
  for (std::size_t i = 0; i < b.rows; ++i) {
    const std::uint64_t row = b.first + i;
    if (limit >= 0 && std::int64_t(v[i]) >= limit)
      p.row(row, "vertex " + std::to_string(v[i]) + " is not below the " + std::to_string(limit) + " " +
                     scope_vertices_name<S>());
    else if (std::int64_t(v[i]) <= c.last_center_vertex)
      p.row(row, "vertex " + std::to_string(v[i]) + " does not increase");
    c.last_center_vertex = std::max<std::int64_t>(c.last_center_vertex, v[i]);
  }
}
template <int S>
void finish_center_vertex(SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems&) {
  f.correction[S].centers = rows;
  f.correction[S].centers_ok = complete;
}

template <int S>
void check_center_triangle(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  const std::uint64_t domain = S == kScanCorrection ? f.domain_triangles : f.base_domain_triangles;
  const std::string domain_name = S == kScanCorrection ? skin_domain_name(f) : "the base model's domain's";
  const std::uint32_t* t = b.as<std::uint32_t>();
  for (std::size_t i = 0; i < b.rows; ++i) {
    if (t[i] == SkinTuple::kUnmapped)
      p.row(b.first + i, "is unmapped (0xffffffff), but every center has a skin tuple");
    else if (domain > 0 && t[i] >= domain)
      p.row(b.first + i, "domain triangle " + std::to_string(t[i]) + " is not below " + domain_name + " " +
                             std::to_string(domain) + " triangles");
  }
}

template <int S>
void check_center_rows(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  const CorrectionFacts& c = f.correction[S];
  if (c.centers_ok) check_indices_below(b, c.centers, "centers (rows of center_vertex)", p);
}
template <int S>
void finish_cluster_centers(SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems&) {
  f.correction[S].cluster_centers = rows;
  f.correction[S].cluster_centers_ok = complete;
}

//! cluster_start: the CSR offsets of the clusters' ranges in cluster_centers.
template <int S>
void check_cluster_start(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  CorrectionFacts& c = f.correction[S];
  const std::uint64_t* x = b.as<std::uint64_t>();
  for (std::size_t i = 0; i < b.rows; ++i) {
    const std::uint64_t row = b.first + i;
    if (row == 0 && x[i] != 0)
      p.row(row, "the first offset is " + std::to_string(x[i]) + ", not 0");
    else if (row > 0 && x[i] < c.last_start)
      p.row(row,
            "offset " + std::to_string(x[i]) + " is below the previous one, " + std::to_string(c.last_start));
    else if (c.cluster_centers_ok && x[i] > c.cluster_centers)
      p.row(row, "offset " + std::to_string(x[i]) + " is past the end of cluster_centers (" +
                     std::to_string(c.cluster_centers) + " rows)");
    c.last_start = x[i];
  }
}
template <int S>
void finish_cluster_start(SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems& p) {
  CorrectionFacts& c = f.correction[S];
  if (!complete) return;
  if (rows == 0) {
    p.add("is empty; it holds one offset per hole cluster and the end of cluster_centers");
    return;
  }
  if (c.cluster_centers_ok && c.last_start != c.cluster_centers)
    p.add("ends at " + std::to_string(c.last_start) + ", not at the " + std::to_string(c.cluster_centers) +
          " rows of cluster_centers");
  c.clusters = rows - 1;
  c.clusters_ok = true;
}

template <int S>
void check_unmapped_covered(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  CorrectionFacts& c = f.correction[S];
  const std::uint8_t* m = b.as<std::uint8_t>();
  if (c.covered.size() < b.first + b.rows) c.covered.resize(b.first + b.rows, 0);
  for (std::size_t i = 0; i < b.rows; ++i) {
    c.covered[b.first + i] = m[i];
    if (m[i] > 1) p.row(b.first + i, "flag " + std::to_string(m[i]) + " is neither 0 nor 1");
  }
}
template <int S>
void finish_unmapped_covered(SubjectFacts& f, std::uint64_t, bool complete, DatasetProblems&) {
  f.correction[S].covered_ok = complete;
}

template <int S>
void check_unmapped_cluster(SubjectFacts& f, const Block& b, DatasetProblems& p) {
  const CorrectionFacts& c = f.correction[S];
  const std::uint32_t* k = b.as<std::uint32_t>();
  for (std::size_t i = 0; i < b.rows; ++i) {
    const std::uint64_t row = b.first + i;
    const bool outside = k[i] == CorrectionRecord::kOutside;
    if (!outside && c.clusters_ok && k[i] >= c.clusters) {
      p.row(row, "cluster " + std::to_string(k[i]) + " is neither below the " + std::to_string(c.clusters) +
                     " clusters (rows of cluster_start - 1) nor 0xffffffff (outside)");
    } else if (c.covered_ok && row < c.covered.size() && c.covered[row] <= 1 &&
               outside == (c.covered[row] == 1)) {
      p.row(row, outside ? std::string("is 0xffffffff (outside), but unmapped_covered says covered (a hole)")
                         : "cluster " + std::to_string(k[i]) +
                               " is a hole cluster, but unmapped_covered says outside");
    }
  }
}

//! The table: read in this order (a dataset after those its checks depend on: base/faces and
//! two_stage/faces before skin/triangle, which indexes their domain; center_vertex and cluster_centers
//! before the datasets indexing them).
const SubjectDataset kSubjectDatasets[] = {
    {nullptr, "base/vertices", Element::F32, 3, rows_any, nullptr,
     check_finite_positions<&SubjectFacts::base_box>,
     [](SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems& p) {
       f.base_vertices = rows;
       f.base_vertices_ok = complete;
       if (rows < 3) p.add("the base model has " + std::to_string(rows) + " vertices");
     }},
    {nullptr, "base/faces", Element::U32, 3, rows_base_faces, "template faces * 4^base_loop_levels",
     [](SubjectFacts& f, const Block& b, DatasetProblems& p) {
       if (f.base_vertices_ok) check_indices_below(b, f.base_vertices, "base vertices", p);
     },
     [](SubjectFacts& f, std::uint64_t rows, bool complete, DatasetProblems& p) {
       if (!complete || !f.info_ok) return;
       if (f.info.domain_levels > 12) {
         p.add("domain_levels " + std::to_string(f.info.domain_levels) + " is implausible");
         return;
       }
       f.base_domain_triangles = rows << (2 * f.info.domain_levels);
       if (!f.two_stage) f.domain_triangles = f.base_domain_triangles;
     }},
    {"two_stage", "two_stage/vertices", Element::F32, 3, rows_any, nullptr,
     check_finite_positions<&SubjectFacts::simplified_box>, finish_simplified_vertices},
    {"two_stage", "two_stage/faces", Element::U32, 3, rows_any, nullptr, check_simplified_faces,
     finish_simplified_faces},
    {"two_stage", "two_stage/triangle", Element::U32, 1, rows_simplified, "rows of two_stage/vertices",
     check_simplified_triangle, finish_simplified_triangle},
    {"two_stage", "two_stage/uvd", Element::F32, 3, rows_simplified, "rows of two_stage/vertices",
     check_simplified_uvd, no_finish},
    {"two_stage", "two_stage/correction/center_vertex", Element::U32, 1, rows_any, nullptr,
     check_center_vertex<kSimplifiedCorrection>, finish_center_vertex<kSimplifiedCorrection>},
    {"two_stage", "two_stage/correction/center_position", Element::F32, 3,
     rows_centers<kSimplifiedCorrection>, "rows of center_vertex", check_all_finite, no_finish},
    {"two_stage", "two_stage/correction/center_triangle", Element::U32, 1,
     rows_centers<kSimplifiedCorrection>, "rows of center_vertex",
     check_center_triangle<kSimplifiedCorrection>, no_finish},
    {"two_stage", "two_stage/correction/center_uvd", Element::F32, 3, rows_centers<kSimplifiedCorrection>,
     "rows of center_vertex", check_all_finite, no_finish},
    {"two_stage", "two_stage/correction/cluster_centers", Element::U32, 1, rows_any, nullptr,
     check_center_rows<kSimplifiedCorrection>, finish_cluster_centers<kSimplifiedCorrection>},
    {"two_stage", "two_stage/correction/outside_centers", Element::U32, 1, rows_any, nullptr,
     check_center_rows<kSimplifiedCorrection>, no_finish},
    {"two_stage", "two_stage/correction/cluster_start", Element::U64, 1, rows_any, nullptr,
     check_cluster_start<kSimplifiedCorrection>, finish_cluster_start<kSimplifiedCorrection>},
    {"two_stage", "two_stage/correction/unmapped_covered", Element::U8, 1,
     rows_scope_unmapped<kSimplifiedCorrection>, "unmapped rows of two_stage/triangle",
     check_unmapped_covered<kSimplifiedCorrection>, finish_unmapped_covered<kSimplifiedCorrection>},
    {"two_stage", "two_stage/correction/unmapped_cluster", Element::U32, 1,
     rows_scope_unmapped<kSimplifiedCorrection>, "unmapped rows of two_stage/triangle",
     check_unmapped_cluster<kSimplifiedCorrection>, no_finish},
    {nullptr, "skin/triangle", Element::U32, 1, rows_vertex_count, "attribute vertex_count",
     [](SubjectFacts& f, const Block& b, DatasetProblems& p) {
       const std::uint32_t* t = b.as<std::uint32_t>();
       // Grown with the rows actually read, never from an attribute (which may be damaged).
       if (f.unmapped.size() < b.first + b.rows) f.unmapped.resize(b.first + b.rows, false);
       for (std::size_t i = 0; i < b.rows; ++i) {
         const std::uint64_t row = b.first + i;
         if (t[i] == SkinTuple::kUnmapped) {
           if (row < f.unmapped.size()) f.unmapped[row] = true;
           continue;
         }
         ++f.mapped_rows;
         if (f.domain_triangles > 0 && t[i] >= f.domain_triangles)
           p.row(row, "domain triangle " + std::to_string(t[i]) + " is not below " + skin_domain_name(f) +
                          " " + std::to_string(f.domain_triangles) + " triangles");
       }
     },
     [](SubjectFacts& f, std::uint64_t, bool complete, DatasetProblems& p) {
       f.unmapped_known = complete && f.info_ok;
       if (f.unmapped_known && f.mapped_rows != f.info.mapped_count)
         p.add(std::to_string(f.mapped_rows) + " rows are mapped but attribute mapped_count is " +
               std::to_string(f.info.mapped_count));
     }},
    {nullptr, "skin/mapped", Element::U8, 1, rows_vertex_count, "attribute vertex_count",
     [](SubjectFacts& f, const Block& b, DatasetProblems& p) {
       const std::uint8_t* m = b.as<std::uint8_t>();
       for (std::size_t i = 0; i < b.rows; ++i) {
         const std::uint64_t row = b.first + i;
         if (m[i] > 1) {
           p.row(row, "flag " + std::to_string(m[i]) + " is neither 0 nor 1");
         } else if (f.unmapped_known && row < f.unmapped.size() && (m[i] == 1) == f.unmapped[row]) {
           p.row(row, "flag " + std::to_string(m[i]) + " disagrees with skin/triangle");
         }
       }
     },
     no_finish},
    {nullptr, "skin/uvd", Element::F32, 3, rows_vertex_count, "attribute vertex_count",
     [](SubjectFacts& f, const Block& b, DatasetProblems& p) {
       // Unmapped rows hold no tuple (stored as written); the mapped ones must be finite numbers, with
       // |d| within the max_offset they were mapped with (relative to their domain's diagonal, which
       // the bounding box of the mesh it subdivides bounds from above).
       check_finite_rows(b, p, f.unmapped_known ? &f.unmapped : nullptr);
       const double diagonal = f.two_stage ? f.simplified_box.diagonal() : f.base_box.diagonal();
       if (!f.unmapped_known || f.max_offset < 0 || !(diagonal > 0)) return;
       const double limit = f.max_offset * diagonal * (1 + 1e-4);
       const float* v = b.as<float>();
       for (std::size_t i = 0; i < b.rows; ++i) {
         const std::uint64_t row = b.first + i;
         const double d = v[3 * i + 2];
         if (row < f.unmapped.size() && !f.unmapped[row] && std::isfinite(d) && std::abs(d) > limit)
           p.row(row, "offset d = " + std::to_string(d) + " exceeds max_offset " +
                          std::to_string(f.max_offset) +
                          " of the domain diagonal (|d| <= " + std::to_string(limit) + ")");
       }
     },
     no_finish},
    // The scan's attributes, each optional on its own (attributes/colour, whose type and channels are
    // the scan's, is checked by Verifier::verify_colour).
    {"attributes/normal", "attributes/normal", Element::F32, 3, rows_vertex_count, "attribute vertex_count",
     no_check, no_finish},
    {"attributes/texcoord", "attributes/texcoord", Element::F32, 2, rows_vertex_count,
     "attribute vertex_count", no_check, no_finish},
    {"attributes/corner_texcoord", "attributes/corner_texcoord", Element::F32, 6, rows_triangles,
     "attribute triangle_count", no_check, no_finish},
    {nullptr, "unmapped/vertex", Element::U32, 1, rows_unmapped, "vertex_count - mapped_count",
     [](SubjectFacts& f, const Block& b, DatasetProblems& p) {
       const std::uint32_t* v = b.as<std::uint32_t>();
       for (std::size_t i = 0; i < b.rows; ++i) {
         const std::uint64_t row = b.first + i;
         if (f.info_ok && v[i] >= f.info.vertex_count) {
           p.row(row, "scan vertex " + std::to_string(v[i]) + " is not below vertex_count " +
                          std::to_string(f.info.vertex_count));
           continue;
         }
         if (std::int64_t(v[i]) <= f.last_unmapped_vertex)
           p.row(row, "scan vertex " + std::to_string(v[i]) + " does not increase");
         else if (f.unmapped_known && !f.unmapped[v[i]])
           p.row(row, "scan vertex " + std::to_string(v[i]) + " is mapped in skin/triangle");
         f.last_unmapped_vertex = std::max<std::int64_t>(f.last_unmapped_vertex, v[i]);
       }
     },
     no_finish},
    {nullptr, "unmapped/position", Element::F32, 3, rows_unmapped, "vertex_count - mapped_count",
     check_all_finite, no_finish},
    {nullptr, "faces", Element::U32, 3, rows_triangles, "attribute triangle_count",
     [](SubjectFacts& f, const Block& b, DatasetProblems& p) {
       if (f.info_ok) check_indices_below(b, f.info.vertex_count, "scan vertices (vertex_count)", p);
     },
     no_finish},
    {"correction", "correction/center_vertex", Element::U32, 1, rows_any, nullptr,
     check_center_vertex<kScanCorrection>, finish_center_vertex<kScanCorrection>},
    {"correction", "correction/center_position", Element::F32, 3, rows_centers<kScanCorrection>,
     "rows of center_vertex", check_all_finite, no_finish},
    {"correction", "correction/center_triangle", Element::U32, 1, rows_centers<kScanCorrection>,
     "rows of center_vertex", check_center_triangle<kScanCorrection>, no_finish},
    {"correction", "correction/center_uvd", Element::F32, 3, rows_centers<kScanCorrection>,
     "rows of center_vertex", check_all_finite, no_finish},
    {"correction", "correction/cluster_centers", Element::U32, 1, rows_any, nullptr,
     check_center_rows<kScanCorrection>, finish_cluster_centers<kScanCorrection>},
    {"correction", "correction/outside_centers", Element::U32, 1, rows_any, nullptr,
     check_center_rows<kScanCorrection>, no_finish},
    {"correction", "correction/cluster_start", Element::U64, 1, rows_any, nullptr,
     check_cluster_start<kScanCorrection>, finish_cluster_start<kScanCorrection>},
    {"correction", "correction/unmapped_covered", Element::U8, 1, rows_scope_unmapped<kScanCorrection>,
     "vertex_count - mapped_count, the rows of unmapped/vertex", check_unmapped_covered<kScanCorrection>,
     finish_unmapped_covered<kScanCorrection>},
    {"correction", "correction/unmapped_cluster", Element::U32, 1, rows_scope_unmapped<kScanCorrection>,
     "vertex_count - mapped_count, the rows of unmapped/vertex", check_unmapped_cluster<kScanCorrection>,
     no_finish},
};

}  // namespace

std::span<const SubjectDataset> subject_datasets() { return kSubjectDatasets; }

SubjectDataset colour_dataset(const char* name, Element element, int cols) {
  return {name, name, element, cols, rows_vertex_count, "attribute vertex_count", no_check, no_finish};
}

}  // namespace skinbank::store::detail

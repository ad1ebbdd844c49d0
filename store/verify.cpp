// Whole-bank verification; what is checked and why: store/verify.h. Layout: docs/bank-format.md.
#include "store/verify.h"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <set>

#include "core/json_text.h"
#include "store/attributes.h"
#include "store/bank.h"
#include "store/bank_internal.h"
#include "store/hdf5_handles.h"

namespace skinbank::store {

using namespace detail;

namespace {

//! Rows per read: a whole number of chunks of the streamed datasets (bank.cpp's kChunkRows: 16,384
//! rows, 65,536 in banks written before), so every chunk is inflated and checksummed exactly once.
constexpr std::uint64_t kBlockRows = 65536;
//! Deflate expands at most about 1032:1; a dataset declaring more rows than its stored bytes could
//! hold at that ratio is damage, and is not read (it would only return fill values, for a long time).
constexpr std::uint64_t kMaxInflation = 1100;
//! Bounds on the walk of a (possibly hostile) file.
constexpr int kMaxDepth = 16;
constexpr std::size_t kMaxObjects = 1u << 20;

std::string message_of(const std::exception& e) { return e.what(); }

// --- facts gathered about one subject while its datasets are read -----------------------------

//! What is learnt of one correction group (docs/bank-format.md "Detail correction") while it is read.
struct CorrectionFacts {
  std::uint64_t centers = 0;  //!< rows of center_vertex (= of every center_* dataset)
  bool centers_ok = false;
  std::int64_t last_center_vertex = -1;
  std::uint64_t cluster_centers = 0;  //!< rows of cluster_centers (= the last cluster_start offset)
  bool cluster_centers_ok = false;
  std::uint64_t clusters = 0;  //!< rows of cluster_start - 1
  bool clusters_ok = false;
  std::uint64_t last_start = 0;       //!< cluster_start's last value read
  std::vector<std::uint8_t> covered;  //!< unmapped_covered, as read
  bool covered_ok = false;
};

//! The two correction groups a subject can have: its own (centers are scan vertices, their tuples on
//! the domain skin/triangle indexes) and the simplified model's of a two-stage subject (centers are
//! simplified vertices, their tuples on the base model's domain, like two_stage/triangle).
enum CorrectionScope { kScanCorrection = 0, kSimplifiedCorrection = 1 };

struct SubjectFacts {
  std::string id;
  std::string group;  //!< "/subjects/<id>"
  bool info_ok = false;
  SubjectInfo info;
  std::uint64_t template_faces = 0;  //!< 0 when the template could not be read
  std::uint64_t base_vertices = 0;
  bool base_vertices_ok = false;
  Box3f base_box, simplified_box;  //!< of base/vertices and two_stage/vertices as read
  //! Largest |d| of a mapped tuple relative to its domain's bounding-box diagonal (the parameter
  //! max_offset the subject was mapped with), or < 0 when not recorded.
  double max_offset = -1;
  std::uint64_t base_domain_triangles = 0;  //!< base faces * 4^domain_levels, 0 when unknown
  //! What skin/triangle indexes: the base model's domain, or for a two-stage subject the simplified
  //! model's (its faces * 4^levels); 0 when unknown.
  std::uint64_t domain_triangles = 0;
  std::vector<bool> unmapped;   //!< per scan vertex, from skin/triangle
  bool unmapped_known = false;  //!< skin/triangle was read whole and matched vertex_count
  std::uint64_t mapped_rows = 0;
  std::int64_t last_unmapped_vertex = -1;
  // two_stage/ (optional)
  bool two_stage = false;                 //!< the subject has a two_stage group
  std::uint32_t two_stage_levels = 0;     //!< its attribute levels
  bool two_stage_levels_ok = false;       //!< read and in [0, 3]
  std::uint64_t simplified_vertices = 0;  //!< rows of two_stage/vertices
  bool simplified_vertices_ok = false;
  std::vector<bool> simplified_unmapped;  //!< per simplified vertex, from two_stage/triangle
  std::uint64_t simplified_unmapped_count = 0;
  bool simplified_unmapped_known = false;
  CorrectionFacts correction[2];  //!< indexed by CorrectionScope
};

//! Collects the problems of one dataset, at most `limit` of them in full.
class DatasetProblems {
 public:
  DatasetProblems(VerifyReport& report, const std::string& subject, const std::string& dataset,
                  std::size_t limit)
      : report_(report), subject_(subject), dataset_(dataset), limit_(limit) {}
  ~DatasetProblems() {
    if (dropped_ > 0)
      report_.problems.push_back(
          {subject_, dataset_, "and " + std::to_string(dropped_) + " more problems of the same dataset"});
  }
  DatasetProblems(const DatasetProblems&) = delete;
  DatasetProblems& operator=(const DatasetProblems&) = delete;

  void add(const std::string& message) {
    ++count_;
    if (count_ <= limit_) {
      report_.problems.push_back({subject_, dataset_, message});
    } else {
      ++dropped_;
    }
  }
  void row(std::uint64_t row, const std::string& message) {
    add("row " + std::to_string(row) + ": " + message);
  }
  std::size_t count() const { return count_; }

 private:
  VerifyReport& report_;
  std::string subject_, dataset_;
  std::size_t limit_, count_ = 0, dropped_ = 0;
};

// --- the known per-subject datasets (docs/bank-format.md) ----------------------------------------

enum class Element { U8, U32, U64, F32 };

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

//! One block of rows as read: `rows` rows of `cols` elements, row-major.
struct Block {
  std::uint64_t first = 0;
  std::size_t rows = 0;
  int cols = 1;
  const void* data = nullptr;
  template <class T>
  const T* as() const {
    return static_cast<const T*>(data);
  }
};

//! A known dataset of a subject: what it holds and what must hold of it. expected_rows returns -1
//! when the facts needed are not known (an attribute or an earlier dataset was unreadable).
struct SubjectDataset {
  //! The optional group (relative to /subjects/<id>) the dataset belongs to: without that group the
  //! entry is skipped (subjects written before it existed, one-stage subjects); with it, the dataset
  //! must be there. nullptr for the datasets every subject has.
  const char* optional_group;
  const char* name;  //!< relative to /subjects/<id>
  Element element;
  int cols;
  std::int64_t (*expected_rows)(const SubjectFacts&);
  const char* rows_rule;  //!< where expected_rows comes from, for the message (nullptr: no rule)
  //! Checks one block (called for every block that read without error).
  void (*check)(SubjectFacts&, const Block&, DatasetProblems&);
  //! After the last block, with rows = the dataset's rows and complete = every block read and the
  //! row count as expected.
  void (*finish)(SubjectFacts&, std::uint64_t rows, bool complete, DatasetProblems&);
};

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

// --- reading ------------------------------------------------------------------------------------

//! The chunk index of a dataset: every stored chunk must have had all filters applied (the filter
//! mask sits in the unchecksummed index; a set bit would make HDF5 skip Fletcher32 and deflate and
//! hand back stored bytes as data), and, when all_chunks (the datasets skinbank writes whole), every
//! chunk of the extent must be stored exactly once (a damaged index key could otherwise hide a chunk,
//! which then reads as fill values without an error).
void check_chunk_index(hid_t dataset, bool all_chunks, std::uint64_t file_bytes, const Where& where,
                       DatasetProblems& problems) {
  PlistHandle dcpl(H5Dget_create_plist(dataset), where, "inspect dataset");
  if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return;
  hsize_t chunk_dims[8] = {};
  const int rank = H5Pget_chunk(dcpl.get(), 8, chunk_dims);
  DataspaceHandle space(H5Dget_space(dataset), where, "inspect dataset");
  hsize_t dims[8] = {};
  if (rank < 1 || H5Sget_simple_extent_ndims(space.get()) != rank ||
      H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 || chunk_dims[0] == 0) {
    problems.add("has an unreadable chunk layout");
    return;
  }
  const bool filtered = H5Pget_nfilters(dcpl.get()) > 0;
  hsize_t chunks = 0;
  check(H5Dget_num_chunks(dataset, space.get(), &chunks), where, "list the chunks of");
  const hsize_t expected = (dims[0] + chunk_dims[0] - 1) / chunk_dims[0];
  if (all_chunks && chunks != expected) {
    problems.add("has " + std::to_string(chunks) + " stored chunks, its " + std::to_string(dims[0]) +
                 " rows need " + std::to_string(expected) + " (damaged chunk index)");
    return;
  }
  std::vector<bool> seen(all_chunks ? std::size_t(expected) : 0, false);
  for (hsize_t i = 0; i < chunks; ++i) {
    hsize_t offset[8] = {};
    unsigned mask = 0;
    haddr_t address = 0;
    hsize_t size = 0;
    check(H5Dget_chunk_info(dataset, space.get(), i, offset, &mask, &address, &size), where,
          "list the chunks of");
    if (file_bytes > 0 && (size > file_bytes || address > file_bytes - size))
      problems.add("chunk at row " + std::to_string(offset[0]) + " claims " + std::to_string(size) +
                   " bytes at offset " + std::to_string(address) + ", beyond the file's " +
                   std::to_string(file_bytes) + " (damaged chunk index)");
    if (filtered && mask != 0)
      problems.add("chunk at row " + std::to_string(offset[0]) +
                   " is marked as stored without its filters (damaged chunk index)");
    if (all_chunks) {
      const hsize_t k = offset[0] / chunk_dims[0];
      if (offset[0] % chunk_dims[0] != 0 || k >= expected || seen[std::size_t(k)])
        problems.add("chunk index lists a chunk at row " + std::to_string(offset[0]) +
                     " twice or out of place (damaged chunk index)");
      else
        seen[std::size_t(k)] = true;
    }
  }
}

class Verifier {
 public:
  Verifier(const std::filesystem::path& path, const VerifyOptions& options, VerifyReport& report)
      : path_(path), name_(path.string()), options_(options), report_(report) {}

  void run();

 private:
  Where at(const std::string& object) const { return Where{name_, object}; }
  void bank_problem(const std::string& dataset, const std::string& message) {
    report_.problems.push_back({subject_of(dataset), dataset, message});
  }
  static std::string subject_of(const std::string& object) {
    constexpr std::string_view prefix = "/subjects/";
    if (!object.starts_with(prefix)) return {};
    const std::string rest = object.substr(prefix.size());
    return rest.substr(0, rest.find('/'));
  }

  void verify_subject(const std::string& id, std::uint64_t template_faces);
  //! Value ranges of the attributes: the similarity (finite positive scale, orthonormal rotation,
  //! finite translation), the fit figures, the parameters (JSON; max_offset kept for skin/uvd).
  void verify_attribute_values(SubjectFacts& facts);
  //! The attributes against the checksum written at commit (a note for subjects written before it).
  void verify_attribute_checksum(const SubjectFacts& facts);
  void verify_known(SubjectFacts& facts, const SubjectDataset& spec);
  //! attributes/colour: uint8 or float32, 3 or 4 channels, a row per scan vertex.
  void verify_colour(SubjectFacts& facts);
  //! Whether the subject has the link `name` ("two_stage/correction": relative to /subjects/<id>).
  bool has_group(const SubjectFacts& f, const std::string& name);
  //! The scalar integer attribute `name` of a subject's group, or nothing (problem reported).
  std::optional<std::uint32_t> uint32_attribute(const SubjectFacts& f, const char* group, const char* name);
  void walk(hid_t group, const std::string& path, int depth);
  void verify_generic(const std::string& path);
  //! Rows and plausibility of a dataset; false (problem reported) when it cannot be read.
  bool extent(hid_t dataset, const std::string& object, std::vector<hsize_t>& dims, std::uint64_t row_bytes,
              DatasetProblems& problems);

  std::filesystem::path path_;
  std::string name_;
  VerifyOptions options_;
  VerifyReport& report_;
  std::unique_ptr<Bank> bank_;
  FileHandle file_;
  PlistHandle links_;           //!< link access: links into other banks followed read-only (link_access)
  PlistHandle dapl_;            //!< dataset access, the same
  std::size_t file_bytes_ = 0;  //!< the cap of one variable-length element
  //! The size of the file `object` is stored in: the bank's, or for a linked subject the other bank's.
  std::uint64_t file_bytes_of(hid_t object) const {
    const hid_t file = H5Iget_file_id(object);
    hsize_t size = 0;
    const bool ok = file >= 0 && H5Fget_filesize(file, &size) >= 0;
    if (file >= 0) H5Fclose(file);
    H5Eclear2(H5E_DEFAULT);
    return ok ? std::uint64_t(size) : file_bytes_;
  }
  std::set<std::string> read_;                        //!< datasets already read (by path)
  std::set<std::pair<unsigned long, haddr_t>> seen_;  //!< objects walked (hard-link cycles)
  std::size_t walked_ = 0;
};

void Verifier::run() {
  silence_hdf5_errors();
  std::error_code ec;
  file_bytes_ = std::size_t(std::filesystem::file_size(path_, ec));
  if (ec) file_bytes_ = 0;
  // 1. Identity and layout version (Bank::open refuses other files and newer layouts).
  std::uint64_t template_faces = 0;
  std::vector<std::string> ids;
  try {
    bank_ = std::make_unique<Bank>(Bank::open(path_, OpenMode::ReadOnly));
    try {
      const TemplateRecord t = bank_->read_template();
      template_faces = t.mesh.faces.size();
      for (const char* d : {"vertices", "faces", "landmark_names", "landmark_vertices"})
        read_.insert(std::string("/template/") + d);
      report_.datasets += 4;
      report_.bytes += t.mesh.vertices.size() * sizeof(Vec3f) + t.mesh.faces.size() * sizeof(Tri) +
                       t.landmark_vertices.size() * 4;
    } catch (const Error& e) {
      bank_problem("/template", message_of(e));
    }
    try {
      ids = bank_->list();
    } catch (const Error& e) {
      bank_problem("/subjects", message_of(e));
    }
  } catch (const Error& e) {
    bank_problem("/", message_of(e));
    return;
  }
  report_.subjects = ids.size();

  PlistHandle fapl(H5Pcreate(H5P_FILE_ACCESS), at("/"), "prepare to open");
  check(H5Pset_file_locking(fapl.get(), false, true), at("/"), "prepare to open");
  try {
    // Through the real file, so that its links resolve from its own folder (not a symbolic link's).
    file_ = FileHandle(H5Fopen(detail::real_path(name_).c_str(), H5F_ACC_RDONLY, fapl.get()), at("/"),
                       "open bank");
    links_ = detail::link_access(file_.get(), at("/"));
    dapl_ = PlistHandle(H5Pcreate(H5P_DATASET_ACCESS), at("/"), "prepare to open");
    detail::follow_links_read_only(dapl_.get(), file_.get(), at("/"));
  } catch (const StoreError& e) {
    bank_problem("/", message_of(e));
    return;
  }

  // 2. The known datasets of every subject, with their checks.
  for (const std::string& id : ids) {
    if (options_.on_subject) options_.on_subject(id);
    const std::size_t before = report_.problems.size();
    verify_subject(id, template_faces);
    // A problem of a subject linked from another bank file (a shard) names that file.
    std::optional<SubjectLink> link;
    try {
      link = bank_->link_of(id);
    } catch (const Error&) {
    }
    if (link)
      for (std::size_t k = before; k < report_.problems.size(); ++k)
        if (report_.problems[k].message.find(link->resolved.string()) == std::string::npos)
          report_.problems[k].message += " (in the linked bank " + link->resolved.string() + ")";
  }

  // 3. Everything else in the file (new datasets, the template if it failed above).
  walk(file_.get(), "", 0);
}

void Verifier::verify_subject(const std::string& id, std::uint64_t template_faces) {
  SubjectFacts f;
  f.id = id;
  f.group = "/subjects/" + id;
  f.template_faces = template_faces;
  try {
    // A subject merged by link is checked in the bank it links into; a missing one is one problem.
    if (const std::optional<SubjectLink> link = bank_->link_of(id)) {
      if (const std::string problem = bank_->link_problem(id); !problem.empty()) {
        report_.problems.push_back({id, f.group, "a link into " + link->resolved.string() + ", " + problem});
        return;
      }
    }
  } catch (const Error& e) {
    report_.problems.push_back({id, f.group, message_of(e)});
    return;
  }
  try {
    f.info = bank_->info(id);
    f.info_ok = true;
    if (f.info.id != id)
      report_.problems.push_back({id, f.group, "attribute id is '" + f.info.id + "', not the group's name"});
    if (f.info.covered_count < f.info.mapped_count)
      report_.problems.push_back({id, f.group, "covered_count is below mapped_count"});
    verify_attribute_values(f);
  } catch (const Error& e) {
    report_.problems.push_back({id, f.group, "attributes: " + message_of(e)});
  }
  verify_attribute_checksum(f);
  // The optional groups' attributes, as SubjectReader reads them.
  f.two_stage = has_group(f, "two_stage");
  if (f.two_stage) {
    if (const auto levels = uint32_attribute(f, "two_stage", "levels")) {
      if (*levels > 3)
        report_.problems.push_back({id, f.group + "/two_stage",
                                    "attribute levels " + std::to_string(*levels) + " is outside [0, 3]"});
      else
        f.two_stage_levels = *levels, f.two_stage_levels_ok = true;
    }
    if (has_group(f, "two_stage/correction")) uint32_attribute(f, "two_stage/correction", "neighbours");
  }
  if (has_group(f, "correction")) uint32_attribute(f, "correction", "neighbours");
  for (const SubjectDataset& spec : kSubjectDatasets) verify_known(f, spec);
  verify_colour(f);
}

void Verifier::verify_colour(SubjectFacts& f) {
  const char* name = "attributes/colour";
  if (!has_group(f, name)) return;
  const std::string object = f.group + "/" + name;
  Element element = Element::U8;
  int cols = 0;
  try {
    DatasetHandle ds(H5Dopen2(file_.get(), object.c_str(), H5P_DEFAULT), at(object), "open dataset");
    TypeHandle type(H5Dget_type(ds.get()), at(object), "inspect dataset");
    DataspaceHandle space(H5Dget_space(ds.get()), at(object), "inspect dataset");
    const H5T_class_t klass = H5Tget_class(type.get());
    const std::size_t size = H5Tget_size(type.get());
    hsize_t dims[2] = {0, 0};
    if (klass == H5T_FLOAT && size == 4)
      element = Element::F32;
    else if (!(klass == H5T_INTEGER && size == 1 && H5Tget_sign(type.get()) == H5T_SGN_NONE))
      cols = -1;
    if (cols == 0 && H5Sget_simple_extent_ndims(space.get()) == 2 &&
        H5Sget_simple_extent_dims(space.get(), dims, nullptr) >= 0 && (dims[1] == 3 || dims[1] == 4))
      cols = int(dims[1]);
  } catch (const Error& e) {
    report_.problems.push_back({f.id, object, message_of(e)});
    return;
  }
  if (cols <= 0) {
    // Left to the walk over every dataset, which still reads its chunks.
    report_.problems.push_back({f.id, object, "is not (rows, 3 or 4) uint8 or float32"});
    return;
  }
  verify_known(f,
               {name, name, element, cols, rows_vertex_count, "attribute vertex_count", no_check, no_finish});
}

void Verifier::verify_attribute_values(SubjectFacts& f) {
  const SubjectInfo& i = f.info;
  const auto problem = [&](const std::string& message) {
    report_.problems.push_back({f.id, f.group, message});
  };
  if (!std::isfinite(i.to_scan.scale) || !(i.to_scan.scale > 0))
    problem("attribute to_scan_scale is " + std::to_string(i.to_scan.scale) +
            ", not a finite positive number");
  const auto& r = i.to_scan.rotation;
  bool rotation_ok = std::all_of(r.begin(), r.end(), [](double x) { return std::isfinite(x); });
  for (int a = 0; a < 3 && rotation_ok; ++a)
    for (int b = 0; b < 3; ++b) {
      const double dot = r[3 * a] * r[3 * b] + r[3 * a + 1] * r[3 * b + 1] + r[3 * a + 2] * r[3 * b + 2];
      if (std::abs(dot - (a == b ? 1.0 : 0.0)) > 1e-5) rotation_ok = false;
    }
  if (!rotation_ok) problem("attribute to_scan_rotation is not an orthonormal 3x3 matrix");
  if (!std::all_of(i.to_scan.translation.begin(), i.to_scan.translation.end(),
                   [](double x) { return std::isfinite(x); }))
    problem("attribute to_scan_translation is not finite");
  for (const auto& [name, value] : {std::pair{"fit_rms", i.fit_rms}, std::pair{"fit_max", i.fit_max}})
    if (!std::isfinite(value) || value < 0)
      problem(std::string("attribute ") + name + " is " + std::to_string(value) +
              ", not a finite non-negative number");
  try {
    const nlohmann::json params = parse_json(i.parameters_json, "attribute 'parameters'");
    if (!params.is_object()) {
      problem("attribute parameters is not a JSON object");
    } else if (const auto it = params.find("max_offset"); it != params.end()) {
      if (!it->is_number() || !std::isfinite(it->get<double>()) || !(it->get<double>() > 0))
        problem("parameter max_offset is not a finite positive number");
      else
        f.max_offset = it->get<double>();
    }
  } catch (const FormatError& e) {
    problem(message_of(e));
  }
}

void Verifier::verify_attribute_checksum(const SubjectFacts& f) {
  try {
    GroupHandle group(H5Gopen2(file_.get(), f.group.c_str(), links_.get()), at(f.group), "open");
    if (check_tri(H5Aexists(group.get(), kAttributesChecksum), at(f.group), "read attribute of") == 0) {
      report_.notes.push_back(
          "subject '" + f.id + "' has no attribute " + kAttributesChecksum +
          " (written before banks had it): its attributes are checked by their ranges only");
      return;
    }
    const std::string stored = read_string_attribute(group.get(), kAttributesChecksum, at(f.group));
    const std::string computed = attributes_checksum(group.get(), at(f.group));
    if (stored != computed)
      report_.problems.push_back({f.id, f.group,
                                  std::string("the attributes do not match their checksum ") +
                                      kAttributesChecksum + " (an attribute was changed after commit)"});
  } catch (const Error& e) {
    report_.problems.push_back({f.id, f.group, "attribute checksum: " + message_of(e)});
  }
}

bool Verifier::has_group(const SubjectFacts& f, const std::string& name) {
  // Link by link: H5Lexists fails (rather than answering no) when an intermediate link is missing.
  std::string path = f.group;
  bool present = H5Lexists(file_.get(), path.c_str(), links_.get()) > 0;
  for (std::size_t start = 0; present && start < name.size();) {
    const std::size_t end = std::min(name.find('/', start), name.size());
    path += "/" + name.substr(start, end - start);
    present = H5Lexists(file_.get(), path.c_str(), links_.get()) > 0;
    start = end + 1;
  }
  H5Eclear2(H5E_DEFAULT);
  return present;
}

std::optional<std::uint32_t> Verifier::uint32_attribute(const SubjectFacts& f, const char* group,
                                                        const char* name) {
  const std::string object = f.group + "/" + group;
  const Where where = at(object);
  const std::string what = std::string("read attribute '") + name + "' of";
  try {
    if (check_tri(H5Aexists_by_name(file_.get(), object.c_str(), name, links_.get()), where, what.c_str()) ==
        0) {
      report_.problems.push_back({f.id, object, std::string("attribute ") + name + " is missing"});
      return std::nullopt;
    }
    AttributeHandle attr(H5Aopen_by_name(file_.get(), object.c_str(), name, H5P_DEFAULT, links_.get()), where,
                         what.c_str());
    TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
    DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
    if (H5Tget_class(type.get()) != H5T_INTEGER || H5Sget_simple_extent_npoints(space.get()) != 1) {
      report_.problems.push_back(
          {f.id, object, std::string("attribute ") + name + " is not a single integer"});
      return std::nullopt;
    }
    std::uint32_t value = 0;
    check(H5Aread(attr.get(), H5T_NATIVE_UINT32, &value), where, what.c_str());
    return value;
  } catch (const StoreError& e) {
    report_.problems.push_back({f.id, object, message_of(e)});
    return std::nullopt;
  }
}

bool Verifier::extent(hid_t dataset, const std::string& object, std::vector<hsize_t>& dims,
                      std::uint64_t row_bytes, DatasetProblems& problems) {
  DataspaceHandle space(H5Dget_space(dataset), at(object), "inspect dataset");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 8) {
    problems.add("has an unreadable dataspace");
    return false;
  }
  dims.assign(std::size_t(std::max(rank, 1)), 1);
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0) {
    problems.add("has an unreadable dataspace");
    return false;
  }
  if (rank == 0) dims = {1};
  // Rows * row_bytes, refused when it overflows or exceeds what the stored bytes can inflate to.
  const std::uint64_t stored = H5Dget_storage_size(dataset);
  // HDF5 allocates a chunk's stored size before reading it: stored bytes beyond the file are damage
  // (a damaged chunk index can ask for more than the whole file).
  const std::uint64_t file_bytes = file_bytes_of(dataset);
  if (file_bytes > 0 && stored > file_bytes) {
    problems.add("claims " + std::to_string(stored) + " stored bytes, more than the file's " +
                 std::to_string(file_bytes) + " (damaged chunk index)");
    return false;
  }
  const std::uint64_t limit = stored * kMaxInflation + kBlockRows * row_bytes;
  if (row_bytes > 0 && dims[0] > limit / row_bytes) {
    problems.add("declares " + std::to_string(dims[0]) + " rows, more than its " + std::to_string(stored) +
                 " stored bytes can hold");
    return false;
  }
  return true;
}

void Verifier::verify_known(SubjectFacts& f, const SubjectDataset& spec) {
  if (spec.optional_group && !has_group(f, spec.optional_group)) return;
  const std::string object = f.group + "/" + spec.name;
  read_.insert(object);
  DatasetProblems problems(report_, f.id, object, options_.problems_per_dataset);
  const Where where = at(object);
  std::uint64_t rows = 0;
  bool complete = false;
  try {
    if (H5Lexists(file_.get(), f.group.c_str(), links_.get()) <= 0 ||
        H5Lexists(file_.get(), object.c_str(), links_.get()) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      problems.add("is missing");
      spec.finish(f, 0, false, problems);
      return;
    }
    DatasetHandle ds(H5Dopen2(file_.get(), object.c_str(), dapl_.get()), where, "open dataset");
    ++report_.datasets;
    TypeHandle type(H5Dget_type(ds.get()), where, "inspect dataset");
    const H5T_class_t klass = H5Tget_class(type.get());
    const bool type_ok = spec.element == Element::F32
                             ? klass == H5T_FLOAT && H5Tget_size(type.get()) == 4
                             : klass == H5T_INTEGER &&
                                   H5Tget_size(type.get()) == element_size(spec.element) &&
                                   H5Tget_sign(type.get()) == H5T_SGN_NONE;
    const std::uint64_t row_bytes = element_size(spec.element) * std::uint64_t(spec.cols);
    std::vector<hsize_t> dims;
    if (!type_ok) {
      problems.add(std::string("is not ") + element_name(spec.element));
    } else if (extent(ds.get(), object, dims, row_bytes, problems)) {
      const std::size_t expected_rank = spec.cols == 1 ? 1 : 2;
      rows = dims[0];
      if (dims.size() != expected_rank || (spec.cols > 1 && dims[1] != hsize_t(spec.cols))) {
        problems.add("has shape other than (rows, " + std::to_string(spec.cols) + ")");
      } else {
        const std::int64_t expected = spec.expected_rows(f);
        bool rows_ok = true;
        if (expected >= 0 && rows != std::uint64_t(expected)) {
          problems.add("has " + std::to_string(rows) + " rows, expected " + std::to_string(expected) + " (" +
                       spec.rows_rule + ")");
          rows_ok = false;
        }
        std::vector<std::uint8_t> buffer(std::size_t(std::min<std::uint64_t>(rows, kBlockRows) * row_bytes));
        const std::size_t before = problems.count();
        check_chunk_index(ds.get(), true, file_bytes_of(ds.get()), where, problems);
        bool all_read = problems.count() == before;
        // A damaged chunk index is not trusted with reads.
        for (std::uint64_t first = 0; all_read && first < rows; first += kBlockRows) {
          const std::size_t n = std::size_t(std::min<std::uint64_t>(kBlockRows, rows - first));
          try {
            DataspaceHandle file_space(H5Dget_space(ds.get()), where, "read");
            const hsize_t start[2] = {first, 0}, count[2] = {n, hsize_t(spec.cols)};
            check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
                  where, "read");
            DataspaceHandle memory_space(H5Screate_simple(int(expected_rank), count, nullptr), where, "read");
            check(H5Dread(ds.get(), memory_type(spec.element), memory_space.get(), file_space.get(),
                          H5P_DEFAULT, buffer.data()),
                  where, "read");
          } catch (const StoreError& e) {
            problems.add("rows " + std::to_string(first) + ".." + std::to_string(first + n - 1) + ": " +
                         message_of(e));
            all_read = false;
            continue;
          }
          report_.bytes += n * row_bytes;
          spec.check(f, Block{first, n, spec.cols, buffer.data()}, problems);
        }
        complete = all_read && rows_ok;
      }
    }
  } catch (const StoreError& e) {
    problems.add(message_of(e));
  }
  spec.finish(f, rows, complete, problems);
}

void Verifier::walk(hid_t group, const std::string& path, int depth) {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
    if (info->type == H5L_TYPE_HARD) static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  const std::string here = path.empty() ? "/" : path;
  if (H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names) < 0) {
    try {
      fail(at(here), "list the links of");
    } catch (const StoreError& e) {
      bank_problem(here, message_of(e));
    }
    return;
  }
  for (const std::string& name : names) {
    const std::string child = path + "/" + name;
    if (depth == 0 && name.starts_with("staging.damaged.")) {
      report_.notes.push_back("/" + name +
                              " is a staging area a writer set aside after a crash tore it "
                              "(not bank content; compact leaves it behind)");
      continue;
    }
    if (depth == 0 && name == "staging") {
      try {
        GroupHandle staging(H5Gopen2(group, "staging", H5P_DEFAULT), at("/staging"), "open group");
        H5G_info_t info{};
        check(H5Gget_info(staging.get(), &info), at("/staging"), "inspect");
        if (info.nlinks > 0)
          report_.notes.push_back("/staging holds " + std::to_string(info.nlinks) +
                                  " leftover(s) of a failed or killed writer (not bank content; the "
                                  "next writer removes them)");
      } catch (const StoreError& e) {
        report_.notes.push_back("/staging is unreadable (not bank content; the next writer replaces it): " +
                                message_of(e));
      }
      continue;
    }
    if (++walked_ > kMaxObjects) {
      bank_problem(here, "holds more than " + std::to_string(kMaxObjects) + " objects; walk stopped");
      return;
    }
    hid_t object = H5Oopen(group, name.c_str(), H5P_DEFAULT);
    if (object < 0) {
      try {
        fail(at(child), "open");
      } catch (const StoreError& e) {
        bank_problem(child, message_of(e));
      }
      continue;
    }
    H5O_info_t info{};
    const bool info_ok = H5Oget_info2(object, &info, H5O_INFO_BASIC) >= 0;
    const H5I_type_t kind = H5Iget_type(object);
    if (!info_ok || !seen_.insert({info.fileno, info.addr}).second) {
      H5Oclose(object);
      H5Eclear2(H5E_DEFAULT);
      continue;  // a second link to an object already walked
    }
    if (kind == H5I_GROUP) {
      if (depth + 1 >= kMaxDepth)
        bank_problem(child, "groups nest deeper than " + std::to_string(kMaxDepth) + " levels");
      else
        walk(object, child, depth + 1);
      H5Oclose(object);
    } else {
      H5Oclose(object);
      if (kind == H5I_DATASET && !read_.count(child)) verify_generic(child);
    }
  }
}

void Verifier::verify_generic(const std::string& object) {
  read_.insert(object);
  DatasetProblems problems(report_, subject_of(object), object, options_.problems_per_dataset);
  const Where where = at(object);
  try {
    DatasetHandle ds(H5Dopen2(file_.get(), object.c_str(), dapl_.get()), where, "open dataset");
    ++report_.datasets;
    TypeHandle type(H5Dget_type(ds.get()), where, "inspect dataset");
    const H5T_class_t klass = H5Tget_class(type.get());
    const htri_t variable = klass == H5T_STRING ? H5Tis_variable_str(type.get()) : 0;
    if (variable > 0 || klass == H5T_VLEN) {
      // Small lists (names): read whole, then free what HDF5 allocated.
      DataspaceHandle space(H5Dget_space(ds.get()), where, "read");
      const hssize_t n = H5Sget_simple_extent_npoints(space.get());
      const std::uint64_t stored = H5Dget_storage_size(ds.get());
      if (n < 0 || std::uint64_t(n) > stored * kMaxInflation / 4 + 65536) {
        problems.add("declares " + std::to_string(n) + " variable-length elements, implausible for its size");
        return;
      }
      const std::size_t element = H5Tget_size(type.get());
      // HDF5 allocates each element from a length stored in the raw data: capped (a variable-length
      // element cannot be larger than the file).
      if (klass != H5T_STRING) {
        problems.add("holds variable-length sequences, which the bank layout has none of");
        return;
      }
      check_vlen_lengths(ds.get(), std::uint64_t(n), file_bytes_, where);
      PlistHandle dxpl = capped_vlen_transfer(file_bytes_, where);
      TypeHandle memory(variable > 0 ? H5Tcopy(type.get()) : H5Tget_native_type(type.get(), H5T_DIR_ASCEND),
                        where, "find a memory type for");
      std::vector<std::uint8_t> buffer(std::size_t(n) * H5Tget_size(memory.get()) + 16, 0);
      check(H5Dread(ds.get(), memory.get(), H5S_ALL, H5S_ALL, dxpl.get(), buffer.data()), where, "read");
      H5Dvlen_reclaim(memory.get(), space.get(), dxpl.get(), buffer.data());
      report_.bytes += std::uint64_t(n) * element;
      return;
    }
    if (H5Tdetect_class(type.get(), H5T_VLEN) != 0) {
      problems.add("has a type with variable-length members, which the bank layout has none of");
      return;
    }
    TypeHandle memory(
        klass == H5T_STRING ? H5Tcopy(type.get()) : H5Tget_native_type(type.get(), H5T_DIR_ASCEND), where,
        "find a memory type for");
    const std::size_t element = H5Tget_size(memory.get());
    std::vector<hsize_t> dims;
    if (element == 0 || element > (1u << 16) || !extent(ds.get(), object, dims, element, problems)) {
      if (element == 0 || element > (1u << 16)) problems.add("has an implausible element size");
      return;
    }
    // Elements per row (all but the first dimension), bounded so one block stays small.
    std::uint64_t row_elements = 1;
    for (std::size_t i = 1; i < dims.size(); ++i) {
      if (dims[i] == 0) return;  // no data
      if (dims[i] > (std::uint64_t(1) << 24) / row_elements) {
        problems.add("has rows of more than 2^24 elements");
        return;
      }
      row_elements *= dims[i];
    }
    const std::uint64_t row_bytes = row_elements * element;
    if (dims[0] > 0 && dims[0] > (H5Dget_storage_size(ds.get()) * kMaxInflation + (1u << 24)) / row_bytes) {
      problems.add("declares " + std::to_string(dims[0]) + " rows, more than its stored bytes can hold");
      return;
    }
    const std::uint64_t block =
        std::max<std::uint64_t>(1, std::min<std::uint64_t>(kBlockRows, (16u << 20) / row_bytes));
    const std::size_t before = problems.count();
    check_chunk_index(ds.get(), false, file_bytes_, where, problems);
    if (problems.count() != before) return;  // reading would trust the damaged index
    std::vector<std::uint8_t> buffer(std::size_t(std::min<std::uint64_t>(dims[0], block) * row_bytes));
    DataspaceHandle space(H5Dget_space(ds.get()), where, "read");
    const PlistHandle dxpl = capped_vlen_transfer(file_bytes_, where);
    const bool scalar = H5Sget_simple_extent_ndims(space.get()) == 0;
    for (std::uint64_t first = 0; first < dims[0]; first += block) {
      const std::uint64_t n = std::min<std::uint64_t>(block, dims[0] - first);
      try {
        if (scalar) {
          check(H5Dread(ds.get(), memory.get(), H5S_ALL, H5S_ALL, dxpl.get(), buffer.data()), where, "read");
        } else {
          std::vector<hsize_t> start(dims.size(), 0), count(dims);
          start[0] = first;
          count[0] = n;
          DataspaceHandle file_space(H5Dget_space(ds.get()), where, "read");
          check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                                    nullptr),
                where, "read");
          DataspaceHandle memory_space(H5Screate_simple(int(count.size()), count.data(), nullptr), where,
                                       "read");
          check(H5Dread(ds.get(), memory.get(), memory_space.get(), file_space.get(), dxpl.get(),
                        buffer.data()),
                where, "read");
        }
        report_.bytes += n * row_bytes;
      } catch (const StoreError& e) {
        problems.add("rows " + std::to_string(first) + ".." + std::to_string(first + n - 1) + ": " +
                     message_of(e));
      }
    }
  } catch (const StoreError& e) {
    problems.add(message_of(e));
  }
}

}  // namespace

VerifyReport verify_bank(const std::filesystem::path& path, const VerifyOptions& options) {
  VerifyReport report;
  Verifier(path, options, report).run();
  return report;
}

std::string format_problem(const VerifyProblem& problem) {
  std::string line;
  if (!problem.subject.empty()) line = "subject '" + problem.subject + "': ";
  return line + problem.dataset + ": " + problem.message;
}

}  // namespace skinbank::store

#pragma once
// Internal to skinbank_store (not installed): what the verification of a bank (store/verify.h) shares
// between its parts: the facts gathered about a subject while its datasets are read, the problems of
// one dataset, the table of the known per-subject datasets (verify_datasets.cpp), the reading of any
// dataset and its chunk index (verify_reading.cpp), the checks of a subject (verify_subject.cpp) and
// the walk of the whole file (verify.cpp).
#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "store/bank.h"
#include "store/detail/bank_internal.h"
#include "store/detail/hdf5_handles.h"
#include "store/verify.h"

namespace skinbank::store::detail {

//! Rows per read: a whole number of chunks of the streamed datasets (bank.cpp's kChunkRows: 16,384
//! rows, 65,536 in banks written before), so every chunk is inflated and checksummed exactly once.
inline constexpr std::uint64_t kBlockRows = 65536;
//! Deflate expands at most about 1032:1; a dataset declaring more rows than its stored bytes could
//! hold at that ratio is damage, and is not read (it would only return fill values, for a long time).
inline constexpr std::uint64_t kMaxInflation = 1100;
//! Bounds on the walk of a (possibly hostile) file.
inline constexpr int kMaxDepth = 16;
inline constexpr std::size_t kMaxObjects = 1u << 20;

inline std::string message_of(const std::exception& e) { return e.what(); }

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

std::size_t element_size(Element e);
hid_t memory_type(Element e);
const char* element_name(Element e);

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

//! The known datasets, in the order they are read (a dataset after those its checks depend on).
std::span<const SubjectDataset> subject_datasets();
//! attributes/colour, of the element type and channels it was found to have: a row per scan vertex.
SubjectDataset colour_dataset(const char* name, Element element, int cols);

//! The chunk index of a dataset: every stored chunk must have had all filters applied (the filter
//! mask sits in the unchecksummed index; a set bit would make HDF5 skip Fletcher32 and deflate and
//! hand back stored bytes as data), and, when all_chunks (the datasets skinbank writes whole), every
//! chunk of the extent must be stored exactly once (a damaged index key could otherwise hide a chunk,
//! which then reads as fill values without an error).
void check_chunk_index(hid_t dataset, bool all_chunks, std::uint64_t file_bytes, const Where& where,
                       DatasetProblems& problems);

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
  //! A dataset of variable-length strings, read whole (its lengths capped first).
  void read_variable_length(hid_t dataset, hid_t type, const Where& where, DatasetProblems& problems);
  //! A dataset of fixed-size elements, read block by block (every chunk inflated and checksummed).
  void read_blocks(hid_t dataset, hid_t memory, const std::vector<hsize_t>& dims, std::uint64_t row_bytes,
                   const Where& where, DatasetProblems& problems);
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

}  // namespace skinbank::store::detail

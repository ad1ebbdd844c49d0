#pragma once
// The skin bank: one HDF5 file holding the template and, per subject, its base model, its similarity
// to the template's normalized frame, its 3D skin, its unmapped vertices and its scan connectivity.
// Layout: docs/bank-format.md. Readable with h5py/h5dump without this code.
//
// Crash safety: a subject is written completely under /staging and then made visible with one link
// move into /subjects; readers never look at /staging, and an opening writer removes leftovers there.
// The order of flushes and moves, and the one remaining risk window, are in docs/bank-format.md.
//
// Errors: every failure of the file (missing, not a bank, locked, corrupt, checksum mismatch, I/O) is
// a StoreError whose message names the bank file, the object inside it and what failed. Objects are
// not thread-safe; one Bank (and its writers/readers) per thread.
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/mesh_attributes.h"
#include "core/types.h"

namespace skinbank::store {

//! scan_point = scale * rotation * normalized_point + translation (rotation row-major).
//! The normalized frame is the template's own frame (paper 000 section 3.2).
struct Similarity {
  double scale = 1.0;
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> translation{0, 0, 0};
};

struct TemplateRecord {
  Mesh mesh;                                     //!< the template as given (before any Loop step)
  std::vector<std::string> landmark_names;       //!< feature point names
  std::vector<std::uint32_t> landmark_vertices;  //!< their template vertex indices
  std::string source;                            //!< file name it was read from
  //! The faces that close the template's mouth (compute/mouth_closure.h), found on the template as
  //! given, before its folds were faired (the fairing flattens them too much to tell the lips apart);
  //! empty when it has none, or in a bank made before they were kept. Derived from the template, so
  //! two templates that differ only here are the same template.
  std::vector<std::uint32_t> mouth_closure;
};

//! The 3D-skin tuple is defined in core/types.h (shared with the geometry code).
using SkinTuple = skinbank::SkinTuple;

//! Attributes of a subject. Everything here is stored as HDF5 attributes of /subjects/<id>.
struct SubjectInfo {
  std::string id;
  std::string source_file;           //!< file name of the scan (no directories)
  std::string source_hash;           //!< "xxh3-64:<16 hex digits>" of the scan file's bytes
  std::uint64_t vertex_count = 0;    //!< scan vertices (= skin tuples)
  std::uint64_t triangle_count = 0;  //!< scan triangles stored
  std::uint64_t mapped_count = 0;
  std::uint64_t covered_count = 0;     //!< vertices inside the base's coverage (mapped ones included)
  std::uint32_t base_loop_levels = 1;  //!< Loop steps from template to base model
  std::uint32_t domain_levels = 2;     //!< further Loop steps from base model to domain
  double fit_rms = 0, fit_max = 0;     //!< base-to-scan distances / scan bbox diagonal
  std::string parameters_json;         //!< every option used, as JSON
  std::string tool_version;
  std::string created_utc;  //!< ISO 8601
  Similarity to_scan;       //!< normalized frame -> scan frame
  // How the fit was judged (docs/bank-format.md "Fit quality"). Subjects stored before these existed
  // read NaN, "" and false.
  double fit_quality = NAN;        //!< min(coverage, 1 - landmark_residual / 0.3); a fit passes at 0.5
  double fit_coverage = NAN;       //!< fraction of base vertices refinement placed on the scan
  double landmark_residual = NAN;  //!< landmarks after the best similarity to the template's, / eye-mouth
  double detection_score = NAN;    //!< the face detector's score (image landmarks only)
  std::string landmark_method;     //!< "image", "icp" or "file"
  bool forced = false;             //!< stored with --force although the fit-quality check failed
  //! The texture image the scan's texture coordinates refer to, as the scan named it (attribute
  //! texture_file, absent when empty).
  std::string texture_file;
  //! Where that image was when the scan was added (an absolute path) and the hash of its bytes
  //! (stream/file_hash.h), so that outputs can carry the image and tell when it has changed since;
  //! both empty when the image was not found (attributes texture_source, texture_hash).
  std::string texture_source, texture_hash;
};

//! The landmarks a subject was fitted with, in the scan frame (/subjects/<id>/landmarks).
struct LandmarkRecord {
  std::vector<std::string> names;  //!< template feature-point names
  std::vector<Vec3f> positions;    //!< one per name
  //! The 68 iBUG points found in pictures (image landmarks only; else empty), and per point 1 when
  //! its ray met the scan.
  std::vector<Vec3f> image_points;
  std::vector<std::uint8_t> image_hit;
};

//! What add() writes, all but the streamed parts.
struct SubjectHeader {
  SubjectInfo info;
  std::vector<Vec3f> base_vertices;  //!< base model in the scan frame; faces are the template's after
                                     //!< base_loop_levels Loop steps (stored too, for readers)
  std::vector<Tri> base_faces;
  LandmarkRecord landmarks;  //!< stored when names is not empty
  //! The scan's attributes the writer will be given (append_attributes, append_faces); their
  //! datasets go under /subjects/<id>/attributes. The texture name goes with info.texture_file.
  AttributeLayout attributes;
};

//! What reconstitution needs to place the unmapped vertices (detail correction and the scan
//! parts outside the template). Stored whole under /subjects/<id>/correction (docs/bank-format.md);
//! a subject written before it existed has none and reconstitutes as before.
struct CorrectionRecord {
  static constexpr std::uint32_t kOutside = 0xffffffffu;
  std::uint32_t neighbours = 0;                 //!< k: mapped neighbours looked up per unmapped vertex
  std::vector<std::uint8_t> unmapped_covered;   //!< per unmapped vertex (K): 1 = inside the base's coverage
  std::vector<std::uint32_t> unmapped_cluster;  //!< per unmapped vertex: hole cluster, or kOutside
  std::vector<std::uint64_t> cluster_start;     //!< clusters + 1 offsets into cluster_centers
  std::vector<std::uint32_t> cluster_centers;   //!< rows of center_*: the centers of each hole cluster
  std::vector<std::uint32_t> outside_centers;   //!< rows of center_*: mapped neighbours of outside vertices
  std::vector<std::uint32_t> center_vertex;     //!< scan vertex index of each center, increasing
  std::vector<Vec3f> center_position;           //!< its original position, scan frame
  std::vector<SkinTuple> center_tuple;          //!< its skin tuple (mapped)
  //! Instead of unmapped_covered / unmapped_cluster held whole (both left empty): a function that
  //! fills their rows [first, first + covered.size()), called by write_correction for consecutive
  //! ranges in increasing order, so that a capture of a large scan need not hold 5 bytes per
  //! unmapped vertex.
  std::function<void(std::uint64_t first, std::span<std::uint8_t> covered, std::span<std::uint32_t> cluster)>
      unmapped_rows;
};

//! How read_correction() returns the per-unmapped-vertex rows.
enum class CorrectionRows {
  Whole,     //!< in unmapped_covered / unmapped_cluster
  Deferred,  //!< left empty: read them in ranges with read_correction_rows()
};

//! Two-stage parameterization (paper 000 sections 4, 5.4-5.5): the simplified model of the
//! scan, its tuples on the base model's domain, and the detail correction of its points that could
//! not be parameterized. The subject's skin/ tuples then refer to the simplified model's domain (the
//! simplified model after `levels` Loop steps). Stored under /subjects/<id>/two_stage.
struct TwoStageRecord {
  std::uint32_t levels = 1;       //!< Loop steps from the simplified model to its domain
  Mesh simplified;                //!< original positions (scan frame) and faces
  std::vector<SkinTuple> tuples;  //!< per simplified vertex, on the base model's domain
  CorrectionRecord correction;    //!< for its unmapped vertices (center rows are simplified vertices)
};

class Bank;

//! A subject stored in another bank file and reached through an HDF5 external link.
struct SubjectLink {
  std::string file;                //!< as stored: relative to the bank's folder, or absolute
  std::filesystem::path resolved;  //!< the file it names, resolved against the bank's folder
};

//! What Bank::compact did.
struct CompactResult {
  std::uint64_t bytes_before = 0, bytes_after = 0;
  std::size_t subjects = 0;  //!< subjects copied (linked ones included)
  std::size_t linked = 0;    //!< of them, links into other banks (kept as links)
};

//! Streams one new subject into /staging. Dropping it without commit() removes what it wrote.
class SubjectWriter {
 public:
  ~SubjectWriter();
  SubjectWriter(const SubjectWriter&) = delete;
  SubjectWriter& operator=(const SubjectWriter&) = delete;
  SubjectWriter(SubjectWriter&&) noexcept;

  //! Tuples for vertices [written, written + tuples.size()), in scan order. For each unmapped tuple
  //! pass its original position in unmapped_positions (same order as the unmapped tuples in this call).
  //! Any piece size works; the writer buffers to whole chunks (docs/bank-format.md gives their size).
  //! \throw StoreError if the tuples appended so far would exceed the header's info.vertex_count, if
  //!        unmapped_positions.size() differs from the number of unmapped tuples in this call, or on
  //!        an HDF5 failure (the writer is then unusable; drop it).
  //! \throw InvalidInput on a non-finite u, v, d of a mapped tuple or a non-finite position.
  void append_skin(std::span<const SkinTuple> tuples, std::span<const Vec3f> unmapped_positions);
  //! Attribute rows (the header's attributes layout) of vertices [written, written + n) in scan order,
  //! n the vertices they hold; any piece size. Every vertex needs its rows before commit().
  //! \throw InvalidInput when the rows do not fit the layout (column counts, one kind missing), or
  //!        would exceed vertex_count; StoreError on an HDF5 failure.
  void append_attributes(const VertexAttributes& rows);
  //! Scan triangles in file order, with their corners' texture coordinates when the header's layout
  //! has them per corner (one entry per face; else empty).
  //! \throw InvalidInput when an index is >= the header's info.vertex_count or the texture coordinates
  //!        do not match the faces; StoreError on HDF5 failure.
  void append_faces(std::span<const Tri> faces, std::span<const CornerTexCoords> texcoords = {});
  //! Stores the correction data (whole, small); at most once, before commit().
  //! \throw InvalidInput when the record is inconsistent (sizes, offsets, rows or vertex indices out of
  //!        range, an unmapped center tuple, non-finite positions); StoreError on HDF5 failure.
  void write_correction(const CorrectionRecord& record);
  //! Stores the two-stage data (whole, small); at most once, before commit(). The skin tuples are
  //! then on the simplified model's domain.
  //! \throw InvalidInput when the record is inconsistent; StoreError on HDF5 failure.
  void write_two_stage(const TwoStageRecord& record);
  //! Sets the final counts (info.triangle_count, mapped_count, ... may be updated here), flushes and
  //! makes the subject visible in one link move. With replace, the old subject is removed afterwards.
  //! \throw StoreError when counts do not match what was appended (vertex_count == tuples == attribute
  //!        rows, mapped_count == mapped tuples, triangle_count == faces, mapped <= covered <= vertex_count),
  //!        when final_info.id differs, or when the id now exists and replace was not asked for.
  void commit(const SubjectInfo& final_info);

 private:
  friend class Bank;
  struct Impl;
  explicit SubjectWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

//! Streams one subject's skin and faces back in chunks.
class SubjectReader {
 public:
  ~SubjectReader();
  SubjectReader(SubjectReader&&) noexcept;
  const SubjectInfo& info() const;
  const std::vector<Vec3f>& base_vertices() const;
  const std::vector<Tri>& base_faces() const;
  //! Tuples [first, first + out.size()); \throw StoreError on a checksum or range error.
  void read_skin(std::uint64_t first, std::span<SkinTuple> out);
  //! Number of unmapped vertices (vertex_count - mapped_count).
  std::uint64_t unmapped_count() const;
  //! Original positions of the unmapped vertices [first, first + out.size()) in scan order, and their
  //! scan vertex indices.
  //! \throw StoreError when the spans differ in size, the range is outside [0, unmapped_count()), or
  //!        on a checksum error.
  void read_unmapped(std::uint64_t first, std::span<std::uint32_t> vertex_index, std::span<Vec3f> position);
  //! Triangles [first, first + out.size()); \throw StoreError on a checksum or range error.
  void read_faces(std::uint64_t first, std::span<Tri> out);
  //! The scan's attributes as stored (none for subjects stored without, and before banks had them).
  const AttributeLayout& attributes() const;
  //! Attribute rows of vertices [first, first + count) into out (cleared first), in attributes()'
  //! layout. \throw StoreError on a range or checksum error.
  void read_attributes(std::uint64_t first, std::size_t count, VertexAttributes& out);
  //! Corner texture coordinates of triangles [first, first + out.size()) (per-corner layout only).
  //! \throw StoreError on a range or checksum error, or when the subject has none.
  void read_corner_texcoords(std::uint64_t first, std::span<CornerTexCoords> out);
  //! The correction data, or nothing for a subject stored without it (older banks).
  //! \throw StoreError when it is present but inconsistent with the subject (damaged bank).
  std::optional<CorrectionRecord> read_correction(CorrectionRows rows = CorrectionRows::Whole);
  //! Rows [first, first + covered.size()) of unmapped_covered / unmapped_cluster, each checked
  //! against the record (a 0/1 flag, a cluster below `clusters` or kOutside, the two agreeing).
  //! \throw StoreError on a range outside the rows, a checksum error or a row that fails its check.
  void read_correction_rows(std::uint64_t first, std::span<std::uint8_t> covered,
                            std::span<std::uint32_t> cluster, std::uint64_t clusters);
  //! The two-stage data, or nothing for a one-stage subject. \throw StoreError when inconsistent.
  std::optional<TwoStageRecord> read_two_stage();

 private:
  friend class Bank;
  struct Impl;
  explicit SubjectReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

enum class OpenMode { ReadOnly, ReadWrite };

//! The version of the HDF5 library in use, e.g. "1.10.8".
std::string hdf5_version();

//! Whether `id` can name a subject: 1 to 128 characters from A-Z a-z 0-9 _ . -, other than "." and ".."
bool valid_subject_id(const std::string& id);

//! Whether banks in different files may be written from several threads at once (the HDF5 library
//! was built thread-safe; its calls are then serialized inside it).
bool threads_may_write_banks();

//! A bank's writer lock (<bank>.lock) taken on its own, before the bank is opened: a writer that
//! works long before it writes (add fits the scan first) holds it from its start, while the bank's
//! bytes stay as they were until it opens the bank to write. Given to Bank::open or Bank::create.
class WriteLock {
 public:
  //! \throw StoreError "bank <path> is locked by pid N", or when the lock file cannot be made.
  static WriteLock acquire(const std::filesystem::path& bank);
  //! The sidecar file the lock of `bank` is taken on: "<bank>.lock" beside the file the path resolves
  //! to (a caller that removes its files on an interrupt registers it). The bank file itself is locked
  //! too, so a hard link to it meets the same lock.
  static std::filesystem::path lock_file(const std::filesystem::path& bank);
  ~WriteLock();
  WriteLock(WriteLock&&) noexcept;
  WriteLock& operator=(WriteLock&&) noexcept;
  WriteLock(const WriteLock&) = delete;
  WriteLock& operator=(const WriteLock&) = delete;

 private:
  friend class Bank;
  struct Impl;
  explicit WriteLock(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

//! An open bank file (RAII over the HDF5 file handle; not copyable).
class Bank {
 public:
  //! Opens an existing bank. ReadWrite takes the writer lock (<bank>.lock) and removes /staging
  //! leftovers; ReadOnly takes no lock and works while a writer has the bank open.
  //! \throw StoreError naming the file when it is missing, not HDF5, not a skinbank bank, of a newer
  //! layout version, or (ReadWrite) "bank <path> is locked by pid N".
  static Bank open(const std::filesystem::path& path, OpenMode mode);
  //! Opens for writing with a lock taken before (WriteLock::acquire on the same path).
  static Bank open(const std::filesystem::path& path, WriteLock lock);
  //! Creates a new bank holding the template (built under a temporary name and moved into place) and
  //! returns it open for writing. \throw StoreError if the file exists (and is not empty: see is_new)
  //! or is locked; InvalidInput if
  //! the template's faces or landmarks index missing vertices or it has non-finite vertices.
  static Bank create(const std::filesystem::path& path, const TemplateRecord& tmpl);
  //! Creates with a lock taken before (WriteLock::acquire on the same path).
  static Bank create(const std::filesystem::path& path, const TemplateRecord& tmpl, WriteLock lock);
  //! The temporary name under which create(), in this process, builds a new bank before moving it into
  //! place (a caller that removes its files on an interrupt registers it).
  static std::filesystem::path creating_path(const std::filesystem::path& path);
  //! Opens for writing if the file exists, else creates it with tmpl.
  static Bank open_or_create(const std::filesystem::path& path, const TemplateRecord& tmpl);
  //! Whether create() makes a new bank at path: nothing is there, or an empty (0-byte) regular file,
  //! such as mktemp makes, which create() replaces.
  static bool is_new(const std::filesystem::path& path);

  ~Bank();
  Bank(Bank&&) noexcept;
  Bank& operator=(Bank&&) noexcept;
  Bank(const Bank&) = delete;
  Bank& operator=(const Bank&) = delete;

  const std::filesystem::path& path() const;
  TemplateRecord read_template() const;
  std::vector<std::string> list() const;  //!< subject ids, sorted
  bool contains(const std::string& id) const;
  SubjectInfo info(const std::string& id) const;  //!< \throw StoreError if absent
  std::vector<Vec3f> base_vertices(const std::string& id) const;
  //! The landmarks the subject was fitted with; empty for subjects stored before they were kept.
  //! \throw StoreError when absent subject, or present but inconsistent.
  LandmarkRecord landmarks(const std::string& id) const;
  //! The scan attributes a subject has (what SubjectReader::attributes() gives), from the datasets'
  //! types and shapes only: no data is read. \throw StoreError when absent or damaged.
  AttributeLayout attributes(const std::string& id) const;

  //! Starts a new subject. \throw StoreError if the id exists and !replace, or the id is not a valid
  //! name ([A-Za-z0-9_.-]{1,128}). \throw InvalidInput when info.vertex_count >= 0xffffffff (scan
  //! vertices are uint32 indices), the base faces index missing vertices or a base vertex is not finite.
  SubjectWriter begin_subject(const SubjectHeader& header, bool replace);
  SubjectReader open_subject(const std::string& id) const;
  //! Removes a subject (its file space is reused by later writes of this session only; compact()
  //! gives it back), made durable by one flush. A linked subject loses its link only; the bank it
  //! points into is not touched. \throw StoreError if absent or the bank is read-only.
  void remove(const std::string& id);
  //! Gives subject `from` the id `to`: a new group with its attributes (id = `to`, the checksum
  //! recomputed) and hard links to its datasets is linked as `to` (flushed), then `from` is removed
  //! (flushed); no data is copied and the old group is never changed. A kill between the two leaves
  //! both ids, each whole; renaming again finishes it.
  //! \throw StoreError if `from` is absent, `to` exists (other than as such a half-done rename) or is
  //! not a valid id, the bank is read-only, or `from` is a link into another bank (its attributes live
  //! there).
  void rename(const std::string& from, const std::string& to);
  //! Copies subject `id` of `other` (a bank with the same template) into this bank under the same id,
  //! byte for byte (H5Ocopy: stored chunks, their checksums and the attributes as they are; a subject
  //! `other` links to is copied from its target). Staged and linked like a commit: copied under
  //! /staging, flushed, moved into /subjects, flushed.
  //! With replace, a subject of that id here is replaced as a replacing commit replaces it.
  //! \throw StoreError if `other` lacks it, this bank has it (and !replace), the templates differ, or on
  //!        I/O failure (the bank then stays as of its last flush, as after a failed commit).
  void copy_subject(const Bank& other, const std::string& id, bool replace = false);
  //! Links subject `id` of the bank file `other` (same template) into this bank under the same id with
  //! an HDF5 external link; the file name is stored relative to this bank's folder (moving both banks
  //! together keeps it valid). Readers follow it read-only; a missing target is a StoreError naming
  //! the file. \throw StoreError as copy_subject, or when the subject in `other` is itself a link or
  //! `other` is this bank.
  void link_subject(const Bank& other, const std::string& id);
  //! Where a linked subject points: the file name as stored and as resolved; nothing for a subject
  //! stored in this file. \throw StoreError if absent.
  std::optional<SubjectLink> link_of(const std::string& id) const;
  //! For a linked subject, what keeps it from being read: "which does not exist", "which is not a
  //! regular file", "which has another template than this bank" or "which cannot be opened: ...";
  //! empty when it can be read, and for a subject stored in this file. \throw StoreError if absent.
  std::string link_problem(const std::string& id) const;
  //! Whether `other` has this bank's template (vertices, faces, landmarks; not the source name).
  bool same_template(const Bank& other) const;

  //! Rewrites the bank at `path` into a new file next to it (<path>.compacting.<pid>), under its writer
  //! lock for the whole time: root attributes, template and every subject copied as they are (H5Ocopy;
  //! links stay links), so the space of removed and replaced subjects is given back. The new file is
  //! fsynced and verified (verify_bank) and only then renamed over the old one (atomic); on any
  //! failure or kill before that the old bank stays as it was and the new file is removed (by the
  //! next compact after a kill). `on_subject` is called before each subject is copied.
  //! \throw StoreError naming the problem (the new file's first verify problem, when it fails).
  static CompactResult compact(const std::filesystem::path& path,
                               const std::function<void(const std::string& id)>& on_subject = {});
  //! The temporary name under which compact(), in this process, builds the new file (a caller that
  //! removes its files on an interrupt registers it).
  static std::filesystem::path compacting_path(const std::filesystem::path& path);

 private:
  struct Impl;
  explicit Bank(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinbank::store

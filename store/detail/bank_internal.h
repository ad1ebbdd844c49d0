#pragma once
// Internal to skinbank_store (not installed): the bank's HDF5 layout constants, element types and
// helpers shared by bank.cpp (the Bank), bank_hdf5.cpp (HDF5 helpers, opening the file),
// bank_create.cpp, bank_writer.cpp (SubjectWriter) and bank_reader.cpp (SubjectReader). Row reading and
// chunked appending are in store/bank_rows.h.
#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "store/bank.h"
#include "store/detail/attributes.h"
#include "store/detail/hdf5_handles.h"
#include "store/detail/writer_lock.h"

namespace skinbank::store {

static_assert(sizeof(Vec3f) == 3 * sizeof(float), "Vec3f rows are read and written as float[3]");
static_assert(sizeof(Tri) == 3 * sizeof(std::uint32_t), "Tri rows are read and written as uint32[3]");

namespace detail {

struct OpenBank;

constexpr const char* kFormatName = "skinbank-bank";
constexpr int kLayoutVersion = 1;
//! Rows per chunk of every large dataset, and the unit the writers buffer before writing: one HDF5
//! chunk per H5Dwrite, each chunk written exactly once (so no chunk is ever read back, re-filtered or
//! reallocated while a subject streams in). A writer holds one chunk of each skin and unmapped
//! dataset plus the codec's buffers, so the chunk is kept small; deflate's 32 KiB window compresses
//! a small chunk nearly as well as a large one (docs/design-notes.md, "Bank chunks").
constexpr hsize_t kChunkRows = 16384;
//! Rows per read of the skin columns: several chunks, which read_rows_direct inflates in parallel.
constexpr hsize_t kReadRows = 4 * kChunkRows;
//! Deflate level (libdeflate for streamed chunks, HDF5's zlib for the small whole datasets): 1 keeps
//! most of the gain of higher levels on shuffled float32/uint32 rows at a fraction of the time
//! (docs/bank-format.md).
constexpr unsigned kDeflateLevel = 1;
//! Raw-data chunk cache per open dataset: one chunk of the widest dataset (65,536 rows of 12 bytes,
//! 768 KiB, as banks written before 16,384-row chunks have them). Reads through HDF5 are sequential
//! (a read that does not start on a chunk, e.g. the unmapped rows of one reconstitution chunk, reuses
//! the chunk the previous read ended in), so a larger cache only adds to the peak of a reconstitute
//! (docs/design-notes.md, "Bank chunks").
constexpr std::size_t kChunkCacheBytes = 1u << 20;
constexpr std::size_t kChunkCacheSlots = 521;  // prime, >> chunks in the cache
//! File space allocated past the EOA before a flush (see OpenBank::flush_durable).
constexpr std::uint64_t kFlushSlack = 1u << 20;
//! The metadata cache of a bank opened read-only (reader_fapl).
constexpr std::size_t kReaderCacheBytes = 2u << 20;
//! Cap on rows of any dataset read whole into memory (template, base): the indices are uint32.
constexpr hsize_t kMaxWholeRows = hsize_t(1) << 32;
//! Cap on one element of a variable-length string dataset (landmark names): its length is stored in
//! unchecksummed raw data, and HDF5 allocates what it says (found by tests/fuzz/fuzz_bank).
constexpr std::size_t kMaxStringBytes = 1u << 16;

// --- element types -------------------------------------------------------------------------------

template <class T>
struct H5Types;
template <>
struct H5Types<float> {
  static hid_t file() { return H5T_IEEE_F32LE; }
  static hid_t memory() { return H5T_NATIVE_FLOAT; }
  static constexpr H5T_class_t klass = H5T_FLOAT;
};
template <>
struct H5Types<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr H5T_class_t klass = H5T_FLOAT;
};
template <>
struct H5Types<std::uint8_t> {
  static hid_t file() { return H5T_STD_U8LE; }
  static hid_t memory() { return H5T_NATIVE_UINT8; }
  static constexpr H5T_class_t klass = H5T_INTEGER;
};
template <>
struct H5Types<std::uint32_t> {
  static hid_t file() { return H5T_STD_U32LE; }
  static hid_t memory() { return H5T_NATIVE_UINT32; }
  static constexpr H5T_class_t klass = H5T_INTEGER;
};
template <>
struct H5Types<std::int32_t> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static constexpr H5T_class_t klass = H5T_INTEGER;
};
template <>
struct H5Types<std::uint64_t> {
  static hid_t file() { return H5T_STD_U64LE; }
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static constexpr H5T_class_t klass = H5T_INTEGER;
};

// --- small helpers -------------------------------------------------------------------------------

//! Row-major element views of the shared vocabulary types (the static_asserts above make them exact).
inline const float* floats(std::span<const Vec3f> v) { return reinterpret_cast<const float*>(v.data()); }
inline float* floats(std::span<Vec3f> v) { return reinterpret_cast<float*>(v.data()); }
inline const std::uint32_t* indices(std::span<const Tri> f) {
  return reinterpret_cast<const std::uint32_t*>(f.data());
}
inline std::uint32_t* indices(std::span<Tri> f) { return reinterpret_cast<std::uint32_t*>(f.data()); }

//! 1 to 128 characters from A-Z a-z 0-9 _ . - (what valid_subject_id asks, "." and ".." allowed: such
//! subjects written before they were refused can still be removed or renamed).
bool subject_name_characters(const std::string& id);

void require_valid_id(const std::string& id, const std::string& bank);

std::string utc_now_iso8601();

std::string subject_path(const std::string& id);

//! The file `path` names, symbolic links followed (as given when it cannot be resolved): where a
//! writer that replaces the file (compact) puts the new one, so that a link to the bank stays a link.
std::filesystem::path real_path(const std::filesystem::path& path);

//! Sets a link (or dataset) access list so that an external link (a subject merged by link) is
//! followed read-only, without HDF5's file lock, its file found relative to the folder of loc's file.
//! A writer would otherwise open the linked bank for writing too.
void follow_links_read_only(hid_t lapl, hid_t loc, const Where& where);

//! A link access list set up by follow_links_read_only.
PlistHandle link_access(hid_t loc, const Where& where);

bool link_exists(hid_t loc, const std::string& name, const Where& where);

AttributeHandle open_attribute(hid_t obj, const char* name, const Where& where);

DatasetHandle open_dataset(hid_t parent, const std::string& name, const Where& where);

//! Refuses a dataset whose rows are not all stored: a chunked one must hold every chunk of its extent
//! (a missing chunk reads as fill values without an error, and an extent declared far beyond what was
//! written would be read chunk by chunk for ever), a contiguous one its whole extent. The chunk
//! count comes from HDF5's chunk index without reading any data.
void check_fully_stored(hid_t dataset, hsize_t rows, std::size_t row_bytes, const Where& where);

void write_string_dataset(hid_t parent, const std::string& name, const std::vector<std::string>& values,
                          const Where& where);

std::vector<std::string> read_string_dataset(hid_t parent, const std::string& name, const Where& where);

//! A group `name` in parent, or with no name an anonymous group (H5Gcreate_anon) in parent's file:
//! linked nowhere until H5Olink, and deleted by HDF5 when its last handle closes before that.
GroupHandle create_group(hid_t parent, const std::optional<std::string>& name, const Where& where);

GroupHandle open_group(hid_t parent, const std::string& name, const Where& where);

std::vector<std::string> link_names(hid_t group, const Where& where);

void check_finite(std::span<const Vec3f> points, const std::string& what);

void check_indices(std::span<const Tri> faces, std::uint64_t vertex_count, const std::string& what,
                   std::uint64_t first = 0);

void write_info(hid_t group, const SubjectInfo& info, const Where& where);

bool has_attribute(hid_t obj, const char* name, const Where& where);

SubjectInfo read_info(hid_t group, const Where& where);
//! read_info from the attributes one by one, never from the summary (what verify compares it with).
SubjectInfo read_info_attributes(hid_t group, const Where& where);
//! The attribute holding all of a subject's info in one JSON object (docs/bank-format.md).
inline constexpr const char* kSummaryAttribute = "summary";
//! The summary of info, or nothing when a value has no JSON form (text that is not UTF-8).
std::optional<std::string> summary_text(const SubjectInfo& info);
//! The info a summary holds, or nothing when it is not a summary (not JSON, a field missing or of
//! another type, counts out of range).
std::optional<SubjectInfo> parse_summary(const std::string& text);
//! parse_summary read with nlohmann::json whatever the text (parse_summary reads summary_text()'s
//! plain form without it: detail/plain_summary.h).
std::optional<SubjectInfo> parse_summary_json(const std::string& text);
//! The name of the first field in which a and b differ (doubles bit for bit, NaN equal to NaN);
//! empty when none does.
std::string info_difference(const SubjectInfo& a, const SubjectInfo& b);

//! File access for writers: keep all metadata in the cache until an explicit flush, so that what is
//! on disk stays the state of the last flush while a subject streams in (docs/bank-format.md,
//! "Crash safety"). HDF5 requires automatic resizing off to disable evictions.
PlistHandle writer_fapl(const Where& where);

//! File access for readers: no HDF5 file lock, so a bank can be read while a writer has it open
//! (readers see the state of the writer's last flush). HDF5_USE_FILE_LOCKING in the environment
//! overrides this setting (docs/bank-format.md, "Locking").
PlistHandle reader_fapl(const Where& where);

void validate_template(const TemplateRecord& tmpl, const std::string& bank);

void check_bank_identity(hid_t file, const std::string& name);

//! Removes what crashed or failed writers left in /staging. Runs under the writer lock, so nobody
//! else is writing. A "<id>.<pid>.old" whose /subjects/<id> is missing can only come from a crash
//! in the middle of a replacing commit's final flush; it is moved back rather than lost.
void clean_staging(OpenBank& bank);

std::shared_ptr<OpenBank> open_file(const std::filesystem::path& path, OpenMode mode, WriterLock lock);

std::string landmark_problem(const LandmarkRecord& l);

TemplateRecord read_template(const OpenBank& b);

//! Whether two templates are the same mesh with the same feature points (the source name aside).
bool same_template(const TemplateRecord& a, const TemplateRecord& b);

//! What makes the bank file a subject link points into unusable ("which does not exist", "which is
//! not a regular file", "which has another template than this bank", "which cannot be opened: ..."),
//! or empty. Remembered per file state in b.
std::string linked_bank_problem(const OpenBank& b, const SubjectLink& link);

//! Copies the group or dataset at `from_path` in `from` (links into other files followed, read-only)
//! to `to_path` in `to` (a new name; its parent must exist), with everything below it: groups with
//! their links (external and soft links as links), datasets with their creation properties (chunks,
//! filters, fill value) and their stored chunks byte for byte (H5Dread_chunk / H5Dwrite_chunk, the
//! checksums and filter masks as they are), and every attribute with its type. This is what H5Ocopy
//! does, done here because HDF5 1.10's H5Ocopy crashes in its own error path when a write fails
//! inside it (a full disk, an I/O error); a failure here is a StoreError, the partial copy left
//! where the caller removes it (under /staging, or in a file that is deleted).
void copy_object(hid_t from, const std::string& from_path, hid_t to, const std::string& to_path,
                 const Where& where);

//! An upper bound of the bytes H5Ocopy of the object at `path` in `loc` writes: the stored bytes of
//! every dataset below it and a generous allowance per object header. \throw StoreError.
std::uint64_t copy_bytes(hid_t loc, const std::string& path, const Where& where);

//! Opens /subjects/<id>, following a link into another bank; a link whose file is missing, not a
//! regular file, of another template or cannot be opened is a StoreError naming that file.
GroupHandle open_subject_group(const OpenBank& b, const std::string& id);

//! The external link /subjects/<id> is, or nothing for a subject stored in the file.
//! \throw StoreError if absent, or a link that is not to /subjects/<id> of another file.
std::optional<SubjectLink> subject_link(const OpenBank& b, const std::string& id);

//! What is wrong with a correction record of a subject with `vertex_count` vertices, `unmapped`
//! unmapped ones and `domain_triangles` domain triangles (0 = unknown); empty when nothing is.
std::string unmapped_row_problem(std::uint8_t covered, std::uint32_t cluster, std::uint64_t clusters,
                                 std::uint64_t row);

//! What is wrong with a correction record (empty when nothing is). With `deferred`, the per-unmapped
//! rows are not in the record (checked as they are written or read).
std::string correction_problem(const CorrectionRecord& c, std::uint64_t vertex_count, std::uint64_t unmapped,
                               std::uint64_t domain_triangles, bool deferred = false);

//! What is wrong with a two-stage record (empty when nothing is); base_domain_triangles 0 = unknown.
std::string two_stage_problem(const TwoStageRecord& t, std::uint64_t base_domain_triangles);

// --- attributes ----------------------------------------------------------------------------------

template <class T>
void write_numeric_attribute(hid_t obj, const char* name, const T* values,
                             std::initializer_list<hsize_t> dims, const Where& where) {
  const std::string what = std::string("write attribute '") + name + "' of";
  std::vector<hsize_t> d(dims);
  DataspaceHandle space(
      d.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(int(d.size()), d.data(), nullptr), where,
      what.c_str());
  if (check_tri(H5Aexists(obj, name), where, what.c_str()) > 0)
    check(H5Adelete(obj, name), where, what.c_str());
  AttributeHandle attr(H5Acreate2(obj, name, H5Types<T>::file(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                       where, what.c_str());
  check(H5Awrite(attr.get(), H5Types<T>::memory(), values), where, what.c_str());
}

template <class T>
void write_scalar_attribute(hid_t obj, const char* name, T value, const Where& where) {
  write_numeric_attribute<T>(obj, name, &value, {}, where);
}

AttributeHandle open_attribute(hid_t obj, const char* name, const Where& where);

template <class T>
void read_numeric_attribute(hid_t obj, const char* name, T* values, hssize_t count, const Where& where) {
  const std::string what = std::string("read attribute '") + name + "' of";
  AttributeHandle attr = open_attribute(obj, name, where);
  TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
  DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
  if (H5Tget_class(type.get()) != H5Types<T>::klass || H5Sget_simple_extent_npoints(space.get()) != count)
    throw StoreError(where.file + ": attribute '" + name + "' of " + where.object +
                     " has the wrong type or size");
  check(H5Aread(attr.get(), H5Types<T>::memory(), values), where, what.c_str());
}

template <class T>
T read_scalar_attribute(hid_t obj, const char* name, const Where& where) {
  T value{};
  read_numeric_attribute<T>(obj, name, &value, 1, where);
  return value;
}

// --- datasets ------------------------------------------------------------------------------------

//! Creates a dataset of `rows` rows of `cols` elements (1-D when cols == 1). Extensible datasets start
//! at `rows` and grow along the rows. Everything non-empty is chunked with shuffle, deflate and
//! Fletcher32 (in that order on write, so the checksum covers the compressed bytes and is verified
//! before anything is inflated); an empty fixed dataset is contiguous (a chunk may not exceed a fixed
//! extent).
template <class T>
DatasetHandle create_dataset(hid_t parent, const std::string& name, hsize_t rows, int cols, bool extensible,
                             const Where& where) {
  const char* what = "create dataset";
  const int rank = cols == 1 ? 1 : 2;
  const hsize_t dims[2] = {rows, hsize_t(cols)};
  const hsize_t maxdims[2] = {extensible ? H5S_UNLIMITED : rows, hsize_t(cols)};
  DataspaceHandle space(H5Screate_simple(rank, dims, maxdims), where, what);
  PlistHandle dcpl(H5Pcreate(H5P_DATASET_CREATE), where, what);
  if (extensible || rows > 0) {
    const hsize_t chunk[2] = {extensible ? kChunkRows : std::min(rows, kChunkRows), hsize_t(cols)};
    check(H5Pset_chunk(dcpl.get(), rank, chunk), where, what);
    if (sizeof(T) > 1) check(H5Pset_shuffle(dcpl.get()), where, what);
    check(H5Pset_deflate(dcpl.get(), kDeflateLevel), where, what);
    check(H5Pset_fletcher32(dcpl.get()), where, what);
  }
  PlistHandle dapl(H5Pcreate(H5P_DATASET_ACCESS), where, what);
  check(H5Pset_chunk_cache(dapl.get(), kChunkCacheSlots, kChunkCacheBytes, 1.0), where, what);
  return DatasetHandle(
      H5Dcreate2(parent, name.c_str(), H5Types<T>::file(), space.get(), H5P_DEFAULT, dcpl.get(), dapl.get()),
      where, what);
}

//! Rows of a dataset after checking its element class, rank and columns.
template <class T>
hsize_t dataset_rows(hid_t dataset, int cols, const Where& where) {
  TypeHandle type(H5Dget_type(dataset), where, "inspect dataset");
  DataspaceHandle space(H5Dget_space(dataset), where, "inspect dataset");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  hsize_t dims[2] = {0, 0};
  if (H5Tget_class(type.get()) != H5Types<T>::klass || rank != (cols == 1 ? 1 : 2) ||
      H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 || (cols > 1 && dims[1] != hsize_t(cols)))
    throw StoreError(where.file + ": dataset " + where.object +
                     " has an unexpected type or shape (damaged bank)");
  return dims[0];
}

// --- the open file -------------------------------------------------------------------------------

//! One open bank file, shared by the Bank and the writers and readers it handed out (so a reader may
//! outlive its Bank object).
struct OpenBank {
  std::filesystem::path path;
  //! The file `path` resolves to (symbolic links followed): what HDF5 opens, so that the links of an
  //! index bank are resolved from the real file's folder, not from a symbolic link's.
  std::filesystem::path real;
  std::string name;
  OpenMode mode = OpenMode::ReadOnly;
  WriterLock lock;  // held for ReadWrite
  FileHandle file;
  std::set<std::string> writing;  // ids of this process's open SubjectWriters
  //! linked_bank_problem's findings by the linked file's name and state, and the template they are
  //! compared with (read once).
  mutable std::map<std::string, std::string> linked_banks;
  mutable std::optional<TemplateRecord> own_template;

  Where at(std::string object) const { return Where{name, std::move(object)}; }

  //! Writes every dirty metadata entry and asks the kernel to put the file on disk (HDF5's sec2
  //! driver does not fsync), so what was flushed survives a power loss, not only a crash.
  void flush_durable(const std::string& object) {
    const Where where = at(object);
    if (sealed) throw StoreError(name + ": an earlier write failed; nothing more is written to the bank");
    // Room first: every metadata entry already has its address below the EOA, so with the file
    // allocated that far (plus slack for entries that grow while being written) the flush cannot
    // hit a full disk halfway (which would leave a superblock pointing past the end of the file).
    haddr_t eoa = 0;
    check(H5Fget_eoa(file.get(), &eoa), where, "flush");
    if (const int fd = descriptor(where); fd >= 0) {
      const int err = ::posix_fallocate(fd, 0, off_t(eoa + kFlushSlack));
      if (err != 0 && err != EOPNOTSUPP && err != EINVAL) {
        seal();
        throw StoreError(name + ": cannot write " + object + ": " + std::strerror(err) +
                         " (the bank is unchanged)");
      }
    }
    if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) {
      seal();
      fail(where, "flush");
    }
    void* handle = nullptr;
    check(H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle), where, "flush");
    // HDF5 cuts the file to its end of allocation before the flush has allocated all of its own
    // metadata (a fractal heap's free-space sections), so the file can end short of the end its new
    // superblock records, which no HDF5 would open: extended here, before the sync.
    if (handle) {
      struct stat st {};
      haddr_t end = 0;
      const int fd = *static_cast<int*>(handle);
      if (H5Fget_eoa(file.get(), &end) >= 0 && ::fstat(fd, &st) == 0 && std::uint64_t(st.st_size) < end &&
          ::ftruncate(fd, off_t(end)) != 0) {
        const int err = errno;
        seal();
        throw StoreError(name + ": cannot write " + object + ": " + std::strerror(err));
      }
    }
    if (handle && ::fsync(*static_cast<int*>(handle)) != 0)
      throw StoreError(name + ": cannot fsync after writing " + object + ": " + std::strerror(errno));
    hold_end_of_allocation(where);
  }

  //! Allocates the file (posix_fallocate) for `bytes` more than HDF5's end of allocation plus a
  //! flush's slack, before a write that must not fail halfway: HDF5 1.10's object copy (H5Ocopy)
  //! crashes in its own error path when a write fails inside it, so a copy is given its room first.
  //! \throw StoreError "<bank>: cannot write <object>: <reason> (the bank is unchanged)" when the
  //!        file cannot grow that far (a file size limit, a full disk); nothing was written then.
  void reserve(std::uint64_t bytes, const std::string& object) {
    const Where where = at(object);
    if (sealed) throw StoreError(name + ": an earlier write failed; nothing more is written to the bank");
    haddr_t eoa = 0;
    check(H5Fget_eoa(file.get(), &eoa), where, "prepare to write");
    if (const int fd = descriptor(where); fd >= 0) {
      const int err = ::posix_fallocate(fd, 0, off_t(eoa + bytes + kFlushSlack));
      if (err != 0 && err != EOPNOTSUPP && err != EINVAL)
        throw StoreError(name + ": cannot write " + object + ": " + std::strerror(err) +
                         " (the bank is unchanged)");
    }
  }

  //! HDF5 ends every flush by cutting the file to its end of allocation (EOA) and only then writes
  //! the superblock that records it. When space at the end was freed since the last flush (a
  //! subject removed, an object header shrunk) that EOA is below the one on disk, and a crash
  //! between the two writes leaves a file shorter than its superblock says, which HDF5 refuses to
  //! open ("truncated file"). One byte allocated to nothing right after each flush (and at open)
  //! keeps the EOA from ever going below the one on disk: HDF5 gives back only free space at the
  //! very end, and that byte is never freed. It costs one byte per flush.
  void hold_end_of_allocation(const Where& where) {
    check(H5Fincrement_filesize(file.get(), 1), where, "hold the end of allocation of");
  }

  int descriptor(const Where& where) const {
    void* handle = nullptr;
    check(H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle), where, "flush");
    return handle ? *static_cast<int*>(handle) : -1;
  }

  //! After a failed write (full disk, I/O error): nothing more may reach the file. Writes of a
  //! subject went past the old end of the file and its metadata is still in HDF5's cache, so the
  //! file is as a killed writer leaves it; letting HDF5 flush now (dropping the writer, closing)
  //! would write a superblock and metadata for data that never made it to disk. The descriptor
  //! HDF5 writes through is replaced by a read-only one of the same file: its later writes fail
  //! (and are ignored on close), the bank stays as of the last successful flush. What lies past
  //! that flush's end of allocation (the failed subject's chunks, the space reserved for the next
  //! flush) is cut off, so a full disk gets its space back now rather than at the next writer.
  void seal() noexcept {
    if (sealed) return;
    sealed = true;
    void* handle = nullptr;
    if (H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle) < 0 || !handle) return;
    const int read_only = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (read_only >= 0) {
      ::dup2(read_only, *static_cast<int*>(handle));
      ::close(read_only);
    }
    H5Eclear2(H5E_DEFAULT);
    give_back_unflushed_space();
  }

  //! Sets the file's size to the end of allocation its superblock on disk records (version 2 or 3,
  //! 8-byte addresses, base address 0, as this code writes; otherwise nothing is changed): cut when
  //! longer, and extended with zeros when shorter, which a flush that failed halfway can leave (HDF5
  //! cuts the file to its end of allocation before it has allocated all of the flush's own metadata).
  void give_back_unflushed_space() const noexcept {
    const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) return;
    unsigned char sb[48];
    const auto le = [&](int at) {
      std::uint64_t v = 0;
      for (int i = 7; i >= 0; --i) v = (v << 8) | sb[at + i];
      return v;
    };
    struct stat st {};
    if (::pread(fd, sb, sizeof sb, 0) == ssize_t(sizeof sb) && std::memcmp(sb, "\x89HDF\r\n\x1a\n", 8) == 0 &&
        (sb[8] == 2 || sb[8] == 3) && sb[9] == 8 && le(12) == 0 && ::fstat(fd, &st) == 0) {
      const std::uint64_t eoa = le(28);
      if (eoa >= sizeof sb && std::uint64_t(st.st_size) != eoa) (void)::ftruncate(fd, off_t(eoa));
    }
    ::close(fd);
  }
  bool sealed = false;

  //! Whether the file can take everything up to HDF5's end of allocation plus the slack a flush may
  //! grow by (posix_fallocate; a file system without it is taken as able to). False under a file size
  //! limit or on a full disk.
  bool room_for_flush() noexcept {
    haddr_t eoa = 0;
    void* handle = nullptr;
    if (H5Fget_eoa(file.get(), &eoa) < 0 || H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle) < 0 ||
        !handle) {
      H5Eclear2(H5E_DEFAULT);
      return true;
    }
    const int err = ::posix_fallocate(*static_cast<int*>(handle), 0, off_t(eoa + kFlushSlack));
    return err == 0 || err == EOPNOTSUPP || err == EINVAL;
  }

  ~OpenBank() {
    // Closing flushes, and a flush that cannot extend the file (a file size limit, a full disk) would
    // leave a superblock whose end lies past the file's: such a writer is sealed instead, the bank
    // staying as of its last flush.
    if (mode == OpenMode::ReadWrite && !sealed && file && !room_for_flush()) seal();
    // Closing would flush the cache through the read-only descriptor and fail halfway (HDF5 1.10
    // then crashes at exit): a sealed file is left to the operating system to close.
    if (sealed) file.release();
  }
};

}  // namespace detail

struct Bank::Impl {
  std::shared_ptr<detail::OpenBank> bank;
};

struct WriteLock::Impl {
  detail::WriterLock lock;
  std::filesystem::path bank;
};

}  // namespace skinbank::store

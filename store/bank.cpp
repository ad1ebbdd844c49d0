// The skin bank on the HDF5 C API. Layout and crash-safety argument: docs/bank-format.md.
#include "store/bank.h"

#include <fcntl.h>
#include <hdf5.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <set>
#include <string_view>
#include <type_traits>

#include "store/chunk_codec.h"
#include "store/hdf5_handles.h"
#include "store/writer_lock.h"

namespace skinbank::store {

using namespace detail;

static_assert(sizeof(Vec3f) == 3 * sizeof(float), "Vec3f rows are read and written as float[3]");
static_assert(sizeof(Tri) == 3 * sizeof(std::uint32_t), "Tri rows are read and written as uint32[3]");

namespace {

constexpr const char* kFormatName = "skinbank-bank";
constexpr int kLayoutVersion = 1;
//! Rows per chunk of every large dataset, and the unit the writers buffer before writing: one HDF5
//! chunk per H5Dwrite, each chunk written exactly once (so no chunk is ever read back, re-filtered or
//! reallocated while a subject streams in). A writer holds one chunk of each skin and unmapped
//! dataset plus the codec's buffers: 16,384 rows keep that near 1 MiB (65,536 rows had been about
//! 3 MiB more of igea `add`'s peak), and deflate (32 KiB window) compresses 192 KiB nearly as well
//! as 768 KiB (the 17M-triangle benchmark subject is 3.7% larger).
constexpr hsize_t kChunkRows = 16384;
//! Rows per read of the skin columns: several chunks, which read_rows_direct inflates in parallel.
constexpr hsize_t kReadRows = 4 * kChunkRows;
//! Deflate level (libdeflate for streamed chunks, HDF5's zlib for the small whole datasets): 1 keeps
//! most of the gain of higher levels on shuffled float32/uint32 rows at a fraction of the time
//! (measured by tests/store/bank_perf_test.cpp; see docs/bank-format.md).
constexpr unsigned kDeflateLevel = 1;
//! Raw-data chunk cache per open dataset: one chunk of the widest dataset (65,536 rows of 12 bytes,
//! 768 KiB, as banks written before 16,384-row chunks have them). Reads through HDF5 are sequential
//! (a read that does not start on a chunk, e.g. the unmapped rows of one reconstitution chunk, reuses
//! the chunk the previous read ended in); 4 MiB per dataset had been 12 MiB of a 17M-triangle
//! reconstitute's 66 MiB peak.
constexpr std::size_t kChunkCacheBytes = 1u << 20;
constexpr std::size_t kChunkCacheSlots = 521;  // prime, >> chunks in the cache
//! File space allocated past the EOA before a flush (see OpenBank::flush_durable).
constexpr std::uint64_t kFlushSlack = 1u << 20;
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
const float* floats(std::span<const Vec3f> v) { return reinterpret_cast<const float*>(v.data()); }
float* floats(std::span<Vec3f> v) { return reinterpret_cast<float*>(v.data()); }
const std::uint32_t* indices(std::span<const Tri> f) {
  return reinterpret_cast<const std::uint32_t*>(f.data());
}
std::uint32_t* indices(std::span<Tri> f) { return reinterpret_cast<std::uint32_t*>(f.data()); }

bool valid_subject_id(const std::string& id) {
  if (id.empty() || id.size() > 128) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
  });
}

void require_valid_id(const std::string& id, const std::string& bank) {
  if (!valid_subject_id(id))
    throw StoreError("invalid subject id '" + id + "' for bank " + bank +
                     ": use 1 to 128 characters from A-Z a-z 0-9 _ . -");
}

std::string utc_now_iso8601() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string subject_path(const std::string& id) { return "/subjects/" + id; }

bool link_exists(hid_t loc, const std::string& name, const Where& where) {
  return check_tri(H5Lexists(loc, name.c_str(), H5P_DEFAULT), where, "look up") > 0;
}

// --- attributes ----------------------------------------------------------------------------------

void write_string_attribute(hid_t obj, const char* name, const std::string& value, const Where& where) {
  TypeHandle type = utf8_string_type(where);
  DataspaceHandle space(H5Screate(H5S_SCALAR), where, "create a dataspace for");
  const std::string what = std::string("write attribute '") + name + "' of";
  if (check_tri(H5Aexists(obj, name), where, what.c_str()) > 0)
    check(H5Adelete(obj, name), where, what.c_str());
  AttributeHandle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), where,
                       what.c_str());
  const char* text = value.c_str();
  check(H5Awrite(attr.get(), type.get(), &text), where, what.c_str());
}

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

AttributeHandle open_attribute(hid_t obj, const char* name, const Where& where) {
  const std::string what = std::string("read attribute '") + name + "' of";
  if (check_tri(H5Aexists(obj, name), where, what.c_str()) == 0)
    throw StoreError(where.file + ": " + where.object + " has no attribute '" + name +
                     "' (not a skinbank bank, or damaged)");
  return AttributeHandle(H5Aopen(obj, name, H5P_DEFAULT), where, what.c_str());
}

std::string read_string_attribute(hid_t obj, const char* name, const Where& where) {
  const std::string what = std::string("read attribute '") + name + "' of";
  AttributeHandle attr = open_attribute(obj, name, where);
  TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
  DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
  if (H5Tget_class(type.get()) != H5T_STRING || H5Sget_simple_extent_npoints(space.get()) != 1)
    throw StoreError(where.file + ": attribute '" + name + "' of " + where.object +
                     " is not a single string");
  if (check_tri(H5Tis_variable_str(type.get()), where, what.c_str()) > 0) {
    check_vlen_attribute(obj, name, where);
    char* text = nullptr;
    check(H5Aread(attr.get(), type.get(), &text), where, what.c_str());
    std::string value = text ? text : "";
    H5free_memory(text);
    return value;
  }
  // Fixed-length (as some h5py or h5py-made files have): NUL- or space-padded bytes.
  const std::size_t size = H5Tget_size(type.get());
  std::string value(size, '\0');
  check(H5Aread(attr.get(), type.get(), value.data()), where, what.c_str());
  value.resize(std::strlen(value.c_str()));
  return value;
}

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

DatasetHandle open_dataset(hid_t parent, const std::string& name, const Where& where) {
  if (!link_exists(parent, name, where))
    throw StoreError(where.file + ": " + where.object + " is missing (damaged bank)");
  PlistHandle dapl(H5Pcreate(H5P_DATASET_ACCESS), where, "open dataset");
  check(H5Pset_chunk_cache(dapl.get(), kChunkCacheSlots, kChunkCacheBytes, 1.0), where, "open dataset");
  DatasetHandle ds(H5Dopen2(parent, name.c_str(), dapl.get()), where, "open dataset");
  // HDF5 allocates a chunk's stored size before reading it, so stored bytes beyond the file are
  // refused up front (a fuzzed chunk index asked for 4 GiB). Only for banks opened read-only: a
  // writer's file can be shorter than what it has allocated until it is flushed. An opened file's
  // size is its real size (HDF5 refuses files shorter than their recorded end).
  unsigned intent = 0;
  const hid_t file = H5Iget_file_id(ds.get());
  hsize_t file_bytes = 0;
  const bool read_only = file >= 0 && H5Fget_intent(file, &intent) >= 0 && !(intent & H5F_ACC_RDWR) &&
                         H5Fget_filesize(file, &file_bytes) >= 0;
  if (file >= 0) H5Fclose(file);
  const hsize_t stored = H5Dget_storage_size(ds.get());
  if (read_only && stored > file_bytes)
    throw StoreError(where.file + ": dataset " + where.object + " claims " + std::to_string(stored) +
                     " stored bytes, more than the file's " + std::to_string(file_bytes) + " (damaged bank)");
  return ds;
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

//! Writes rows [first, first + rows) from data (row-major, cols per row).
template <class T>
void write_rows(hid_t dataset, hsize_t first, hsize_t rows, int cols, const T* data, const Where& where) {
  if (rows == 0) return;
  const char* what = "write";
  const int rank = cols == 1 ? 1 : 2;
  const hsize_t start[2] = {first, 0};
  const hsize_t count[2] = {rows, hsize_t(cols)};
  DataspaceHandle file_space(H5Dget_space(dataset), where, what);
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), where, what);
  DataspaceHandle memory_space(H5Screate_simple(rank, count, nullptr), where, what);
  check(H5Dwrite(dataset, H5Types<T>::memory(), memory_space.get(), file_space.get(), H5P_DEFAULT, data),
        where, what);
}

//! Calls f(c, buffer, scratch) for chunks c = 0..chunks-1: on this thread with `single`'s two buffers
//! when there is one chunk, else in parallel with a pair of buffers per thread (chunk codec work).
using ChunkBuffers = std::pair<std::vector<std::uint8_t>, std::vector<std::uint8_t>>;
template <class F>
void for_each_chunk(std::size_t chunks, ChunkBuffers& single, const F& f) {
  if (chunks == 1) {
    f(std::size_t(0), single.first, single.second);
    return;
  }
  tbb::enumerable_thread_specific<ChunkBuffers> local;
  tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
    auto& [buffer, scratch] = local.local();
    f(c, buffer, scratch);
  });
}

//! The bank's own chunks read without HDF5's filter pipeline: raw chunks (H5Dread_chunk) checked and
//! inflated here with libdeflate (chunk_codec.h), several times faster than HDF5's zlib; several chunks
//! of one call are decoded in parallel. Only for datasets stored exactly as the bank writes them
//! (chunks of whole rows, shuffle + deflate + Fletcher32, the native type) and reads that start on a
//! chunk; false (nothing read) otherwise, and HDF5 reads them. A bad checksum or stream is reported
//! as HDF5's would be (check() in hdf5_handles.cpp).
template <class T>
bool read_rows_direct(hid_t dataset, hsize_t first, hsize_t rows, int cols, T* data, const Where& where) {
  PlistHandle dcpl(H5Dget_create_plist(dataset), where, "read");
  hsize_t chunk[2] = {0, 0};
  const int rank = cols == 1 ? 1 : 2;
  if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED || H5Pget_chunk(dcpl.get(), 2, chunk) != rank || chunk[0] == 0 ||
      first % chunk[0] != 0 || (rank == 2 && chunk[1] != hsize_t(cols)) || H5Pget_nfilters(dcpl.get()) != 3)
    return false;
  const H5Z_filter_t expected[3] = {H5Z_FILTER_SHUFFLE, H5Z_FILTER_DEFLATE, H5Z_FILTER_FLETCHER32};
  for (unsigned k = 0; k < 3; ++k) {
    unsigned flags = 0, config = 0;
    std::size_t n = 0;
    if (H5Pget_filter2(dcpl.get(), k, &flags, &n, nullptr, 0, nullptr, &config) != expected[k]) return false;
  }
  {
    TypeHandle type(H5Dget_type(dataset), where, "read");
    if (H5Tequal(type.get(), H5Types<T>::memory()) <= 0) return false;
  }
  const std::size_t row_elements = std::size_t(cols), chunk_rows = std::size_t(chunk[0]);
  const std::size_t raw_bytes = chunk_rows * row_elements * sizeof(T);
  const std::size_t chunks = std::size_t((rows + chunk_rows - 1) / chunk_rows);
  // Raw chunks, in order (HDF5 is not thread-safe); a chunk HDF5 has not allocated (fill values)
  // sends the whole read back to HDF5.
  struct Stored {
    std::vector<std::uint8_t> bytes;
  };
  thread_local std::vector<Stored> buffers;
  std::vector<Stored>& stored = buffers;  // this thread's, also inside the parallel decode below
  if (stored.size() < chunks) stored.resize(chunks);
  for (std::size_t c = 0; c < chunks; ++c) {
    const hsize_t offset[2] = {first + c * chunk_rows, 0};
    hsize_t nbytes = 0;
    if (H5Dget_chunk_storage_size(dataset, offset, &nbytes) < 0 || nbytes == 0) return false;
    // Deflate expands incompressible data by a few bytes per 16 KiB block: more is damage, and is
    // left to HDF5 to report rather than allocated here.
    if (nbytes > raw_bytes + raw_bytes / 64 + 1024) return false;
    stored[c].bytes.resize(std::size_t(nbytes));
    std::uint32_t mask = 0;
    check(H5Dread_chunk(dataset, H5P_DEFAULT, offset, &mask, stored[c].bytes.data()), where, "read");
    if (mask != 0) return false;  // stored with a filter skipped: HDF5 knows what to do
  }
  std::vector<detail::DecodeStatus> status(chunks, detail::DecodeStatus::Ok);
  auto decode = [&](std::size_t c, std::vector<std::uint8_t>& raw, std::vector<std::uint8_t>& scratch) {
    const std::size_t done = c * chunk_rows, n = std::min<std::size_t>(std::size_t(rows) - done, chunk_rows);
    T* out = data + done * row_elements;
    // A whole chunk decodes in place; the last, partial one through a buffer.
    void* target = out;
    if (n < chunk_rows) {
      raw.resize(raw_bytes);
      target = raw.data();
    }
    status[c] = detail::decode_chunk(stored[c].bytes.data(), stored[c].bytes.size(), sizeof(T), target, raw_bytes,
                                     scratch);
    if (status[c] == detail::DecodeStatus::Ok && n < chunk_rows) std::memcpy(out, raw.data(), n * row_elements * sizeof(T));
  };
  thread_local ChunkBuffers single;
  for_each_chunk(chunks, single, decode);
  for (std::size_t c = 0; c < chunks; ++c) {
    if (status[c] == detail::DecodeStatus::Checksum) throw checksum_mismatch(where);
    if (status[c] == detail::DecodeStatus::Corrupt)
      throw StoreError(where.file + ": dataset " + where.object + ": the chunk at row " +
                       std::to_string(first + c * chunk_rows) + " does not decompress (damaged bank)");
  }
  if (stored.size() > 4) stored.resize(4);  // keep a few chunks' buffers, not a large read's
  return true;
}

//! Reads rows [first, first + rows) into data; the caller checked the range.
template <class T>
void read_rows(hid_t dataset, hsize_t first, hsize_t rows, int cols, T* data, const Where& where) {
  if (rows == 0) return;
  if (read_rows_direct<T>(dataset, first, rows, cols, data, where)) return;
  const char* what = "read";
  const int rank = cols == 1 ? 1 : 2;
  const hsize_t start[2] = {first, 0};
  const hsize_t count[2] = {rows, hsize_t(cols)};
  DataspaceHandle file_space(H5Dget_space(dataset), where, what);
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), where, what);
  DataspaceHandle memory_space(H5Screate_simple(rank, count, nullptr), where, what);
  check(H5Dread(dataset, H5Types<T>::memory(), memory_space.get(), file_space.get(), H5P_DEFAULT, data),
        where, what);
}

template <class T>
void write_whole(hid_t parent, const std::string& name, const T* data, hsize_t rows, int cols,
                 const Where& where) {
  DatasetHandle ds = create_dataset<T>(parent, name, rows, cols, false, where);
  write_rows<T>(ds.get(), 0, rows, cols, data, where);
  ds.close(where, "write");  // closing writes the data: a failure here is a failed write
}

//! Reads a whole (small) dataset of Row = cols elements of T.
template <class Row, class T>
std::vector<Row> read_whole(hid_t parent, const std::string& name, int cols, const Where& where) {
  static_assert(sizeof(Row) % sizeof(T) == 0, "a row is a whole number of elements");
  DatasetHandle ds = open_dataset(parent, name, where);
  const hsize_t rows = dataset_rows<T>(ds.get(), cols, where);
  // Checked before allocating: deflate expands at most about 1032:1, so a row count that the stored
  // bytes cannot hold is damage, not a big dataset.
  const hsize_t stored = H5Dget_storage_size(ds.get());
  if (rows > kMaxWholeRows || rows * sizeof(Row) > stored * 1100 + 65536)
    throw StoreError(where.file + ": dataset " + where.object + " declares " + std::to_string(rows) +
                     " rows, more than its " + std::to_string(stored) + " stored bytes can hold (damaged bank)");
  std::vector<Row> out(rows);
  read_rows<T>(ds.get(), 0, rows, cols, reinterpret_cast<T*>(out.data()), where);
  return out;
}

void write_string_dataset(hid_t parent, const std::string& name, const std::vector<std::string>& values,
                          const Where& where) {
  TypeHandle type = utf8_string_type(where);
  const hsize_t dims[1] = {values.size()};
  DataspaceHandle space(H5Screate_simple(1, dims, nullptr), where, "create dataset");
  DatasetHandle ds(
      H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), where,
      "create dataset");
  std::vector<const char*> pointers;
  pointers.reserve(values.size());
  for (const auto& v : values) pointers.push_back(v.c_str());
  if (!values.empty())
    check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()), where, "write");
}

std::vector<std::string> read_string_dataset(hid_t parent, const std::string& name, const Where& where) {
  DatasetHandle ds = open_dataset(parent, name, where);
  TypeHandle type(H5Dget_type(ds.get()), where, "read");
  DataspaceHandle space(H5Dget_space(ds.get()), where, "read");
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (H5Tget_class(type.get()) != H5T_STRING || H5Sget_simple_extent_ndims(space.get()) != 1 || n < 0 ||
      hsize_t(n) > kMaxWholeRows)
    throw StoreError(where.file + ": dataset " + where.object + " is not a list of strings (damaged bank)");
  std::vector<std::string> out;
  out.reserve(std::size_t(n));
  if (n == 0) return out;
  if (check_tri(H5Tis_variable_str(type.get()), where, "read") > 0) {
    // Each string's length comes from the file; none may be longer than a landmark name can be.
    check_vlen_lengths(ds.get(), std::uint64_t(n), kMaxStringBytes, where);
    PlistHandle dxpl = capped_vlen_transfer(kMaxStringBytes, where);
    std::vector<char*> pointers(std::size_t(n), nullptr);
    check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, dxpl.get(), pointers.data()), where, "read");
    for (char* p : pointers) out.emplace_back(p ? p : "");
    H5Dvlen_reclaim(type.get(), space.get(), dxpl.get(), pointers.data());
  } else {
    const std::size_t size = H5Tget_size(type.get());
    std::vector<char> buffer(size * std::size_t(n) + 1, '\0');
    check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()), where, "read");
    for (hssize_t i = 0; i < n; ++i) {
      const char* p = buffer.data() + std::size_t(i) * size;
      out.emplace_back(p, strnlen(p, size));
    }
  }
  return out;
}

//! A group `name` in parent, or with no name an anonymous group (H5Gcreate_anon) in parent's file:
//! linked nowhere until H5Olink, and deleted by HDF5 when its last handle closes before that.
GroupHandle create_group(hid_t parent, const std::optional<std::string>& name, const Where& where) {
  // Links stay in the group's object header (compact storage), which carries a checksum, up to 64 of
  // them. Past HDF5's default of 8 they would move to dense storage, a fractal heap whose direct blocks
  // have no checksum: one damaged byte there made HDF5 1.10 free a garbage pointer while iterating the
  // group (a 9-dataset `correction` group, `verify` crashed; BankReliability.RandomByteFlips...).
  PlistHandle gcpl(H5Pcreate(H5P_GROUP_CREATE), where, "prepare to create group");
  check(H5Pset_link_phase_change(gcpl.get(), 64, 48), where, "prepare to create group");
  const hid_t id = name ? H5Gcreate2(parent, name->c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT)
                        : H5Gcreate_anon(parent, gcpl.get(), H5P_DEFAULT);
  return GroupHandle(id, where, "create group");
}

GroupHandle open_group(hid_t parent, const std::string& name, const Where& where) {
  return GroupHandle(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), where, "open group");
}

std::vector<std::string> link_names(hid_t group, const Where& where) {
  std::vector<std::string> names;
  auto callback = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  check(H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, nullptr, callback, &names), where, "list");
  return names;
}

void check_finite(std::span<const Vec3f> points, const std::string& what) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!is_finite(points[i])) throw InvalidInput(what + ": point " + std::to_string(i) + " is not finite");
}

void check_indices(std::span<const Tri> faces, std::uint64_t vertex_count, const std::string& what,
                   std::uint64_t first = 0) {
  for (std::size_t i = 0; i < faces.size(); ++i)
    for (std::uint32_t v : faces[i])
      if (v >= vertex_count)
        throw InvalidInput(what + ": triangle " + std::to_string(first + i) + " uses vertex " +
                           std::to_string(v) + " of " + std::to_string(vertex_count));
}

// --- subject attributes --------------------------------------------------------------------------

void write_info(hid_t group, const SubjectInfo& info, const Where& where) {
  write_string_attribute(group, "id", info.id, where);
  write_string_attribute(group, "source_file", info.source_file, where);
  write_string_attribute(group, "source_hash", info.source_hash, where);
  write_scalar_attribute<std::uint64_t>(group, "vertex_count", info.vertex_count, where);
  write_scalar_attribute<std::uint64_t>(group, "triangle_count", info.triangle_count, where);
  write_scalar_attribute<std::uint64_t>(group, "mapped_count", info.mapped_count, where);
  write_scalar_attribute<std::uint64_t>(group, "covered_count", info.covered_count, where);
  write_scalar_attribute<std::uint32_t>(group, "base_loop_levels", info.base_loop_levels, where);
  write_scalar_attribute<std::uint32_t>(group, "domain_levels", info.domain_levels, where);
  write_scalar_attribute<double>(group, "fit_rms", info.fit_rms, where);
  write_scalar_attribute<double>(group, "fit_max", info.fit_max, where);
  write_string_attribute(group, "parameters", info.parameters_json, where);
  write_string_attribute(group, "tool_version", info.tool_version, where);
  write_string_attribute(group, "created_utc", info.created_utc, where);
  write_scalar_attribute<double>(group, "to_scan_scale", info.to_scan.scale, where);
  write_numeric_attribute<double>(group, "to_scan_rotation", info.to_scan.rotation.data(), {3, 3}, where);
  write_numeric_attribute<double>(group, "to_scan_translation", info.to_scan.translation.data(), {3}, where);
  write_scalar_attribute<double>(group, "fit_quality", info.fit_quality, where);
  write_scalar_attribute<double>(group, "fit_coverage", info.fit_coverage, where);
  write_scalar_attribute<double>(group, "landmark_residual", info.landmark_residual, where);
  write_scalar_attribute<double>(group, "detection_score", info.detection_score, where);
  write_string_attribute(group, "landmark_method", info.landmark_method, where);
  write_scalar_attribute<std::uint8_t>(group, "forced", info.forced ? 1 : 0, where);
}

bool has_attribute(hid_t obj, const char* name, const Where& where) {
  return check_tri(H5Aexists(obj, name), where, "look up an attribute of") > 0;
}

SubjectInfo read_info(hid_t group, const Where& where) {
  SubjectInfo info;
  info.id = read_string_attribute(group, "id", where);
  info.source_file = read_string_attribute(group, "source_file", where);
  info.source_hash = read_string_attribute(group, "source_hash", where);
  info.vertex_count = read_scalar_attribute<std::uint64_t>(group, "vertex_count", where);
  info.triangle_count = read_scalar_attribute<std::uint64_t>(group, "triangle_count", where);
  info.mapped_count = read_scalar_attribute<std::uint64_t>(group, "mapped_count", where);
  info.covered_count = read_scalar_attribute<std::uint64_t>(group, "covered_count", where);
  info.base_loop_levels = read_scalar_attribute<std::uint32_t>(group, "base_loop_levels", where);
  info.domain_levels = read_scalar_attribute<std::uint32_t>(group, "domain_levels", where);
  info.fit_rms = read_scalar_attribute<double>(group, "fit_rms", where);
  info.fit_max = read_scalar_attribute<double>(group, "fit_max", where);
  info.parameters_json = read_string_attribute(group, "parameters", where);
  info.tool_version = read_string_attribute(group, "tool_version", where);
  info.created_utc = read_string_attribute(group, "created_utc", where);
  info.to_scan.scale = read_scalar_attribute<double>(group, "to_scan_scale", where);
  read_numeric_attribute<double>(group, "to_scan_rotation", info.to_scan.rotation.data(), 9, where);
  read_numeric_attribute<double>(group, "to_scan_translation", info.to_scan.translation.data(), 3, where);
  // The fit-quality attributes are absent from subjects stored before they existed.
  if (has_attribute(group, "fit_quality", where)) {
    info.fit_quality = read_scalar_attribute<double>(group, "fit_quality", where);
    info.fit_coverage = read_scalar_attribute<double>(group, "fit_coverage", where);
    info.landmark_residual = read_scalar_attribute<double>(group, "landmark_residual", where);
    info.detection_score = read_scalar_attribute<double>(group, "detection_score", where);
    info.landmark_method = read_string_attribute(group, "landmark_method", where);
    info.forced = read_scalar_attribute<std::uint8_t>(group, "forced", where) != 0;
  }
  if (info.mapped_count > info.vertex_count || info.covered_count > info.vertex_count)
    throw StoreError(where.file + ": " + where.object +
                     " has mapped_count or covered_count above vertex_count (damaged bank)");
  return info;
}

//! A writer's chunk-encoding buffers, shared by all its RowAppenders (they write one at a time, so one
//! set of buffers serves them all instead of one per dataset).
struct EncodeBuffers {
  ChunkBuffers single;                            // padding and shuffle buffers of a one-chunk write
  std::vector<std::vector<std::uint8_t>> encoded;  // one per chunk of the rows being written
};

//! Streams rows of one extensible dataset, one whole chunk per write (see kChunkRows). The row buffer
//! is allocated at the first buffered row and released by finish().
template <class T>
class RowAppender {
 public:
  RowAppender() = default;
  RowAppender(DatasetHandle dataset, int cols, Where where, std::shared_ptr<EncodeBuffers> buffers)
      : dataset_(std::move(dataset)), cols_(cols), where_(std::move(where)), buffers_(std::move(buffers)) {}

  //! Room for up to max_rows rows in the buffer; fill some and call advance().
  std::span<T> room(std::size_t max_rows) {
    if (buffer_.empty()) buffer_.resize(kChunkRows * std::size_t(cols_));
    const std::size_t rows = std::min<std::size_t>(max_rows, kChunkRows - buffered_);
    return {buffer_.data() + buffered_ * std::size_t(cols_), rows * std::size_t(cols_)};
  }
  void advance(std::size_t rows) {
    buffered_ += rows;
    if (buffered_ == kChunkRows) flush_buffer();
  }
  //! Appends rows from data (rows * cols elements); whole chunks go to the file without a copy.
  void append(const T* data, std::size_t rows) {
    while (rows > 0) {
      if (buffered_ == 0 && rows >= kChunkRows) {
        const std::size_t whole = rows / kChunkRows * kChunkRows;
        extend_and_write(data, whole);
        data += whole * std::size_t(cols_);
        rows -= whole;
        continue;
      }
      std::span<T> slot = room(rows);
      std::copy_n(data, slot.size(), slot.data());
      const std::size_t n = slot.size() / std::size_t(cols_);
      data += slot.size();
      rows -= n;
      advance(n);
    }
  }
  //! Writes what is buffered (the last, partial chunk) and releases the buffer.
  void finish() {
    flush_buffer();
    buffer_ = std::vector<T>();  // (`= {}` would keep the capacity)
  }
  std::uint64_t rows() const { return written_ + buffered_; }
  void close() { dataset_.reset(); }

 private:
  void flush_buffer() {
    if (buffered_ == 0) return;
    extend_and_write(buffer_.data(), buffered_);
    buffered_ = 0;
  }
  //! Grows the dataset by rows and writes them chunk by chunk, each encoded here (chunk_codec.h) and
  //! stored with H5Dwrite_chunk. Writes start on a chunk boundary; a last partial chunk is padded
  //! with zeros to the full chunk size, as HDF5 itself stores edge chunks.
  void extend_and_write(const T* data, std::size_t rows) {
    const hsize_t dims[2] = {written_ + rows, hsize_t(cols_)};
    check(H5Dset_extent(dataset_.get(), dims), where_, "extend");
    const std::size_t row_bytes = sizeof(T) * std::size_t(cols_);
    const std::size_t chunks = (rows + kChunkRows - 1) / kChunkRows;
    // Several chunks at once are encoded in parallel (the caller's rows are not touched), then
    // written in order: HDF5 itself is not thread-safe.
    std::vector<std::vector<std::uint8_t>>& encoded = buffers_->encoded;
    if (encoded.size() < chunks) encoded.resize(chunks);
    auto encode = [&](std::size_t c, std::vector<std::uint8_t>& padded, std::vector<std::uint8_t>& scratch) {
      const std::size_t done = c * kChunkRows, n = std::min<std::size_t>(rows - done, kChunkRows);
      const void* chunk = data + done * std::size_t(cols_);
      if (n < kChunkRows) {
        padded.assign(kChunkRows * row_bytes, 0);
        std::memcpy(padded.data(), chunk, n * row_bytes);
        chunk = padded.data();
      }
      encode_chunk(chunk, kChunkRows * row_bytes, sizeof(T), int(kDeflateLevel), encoded[c], scratch);
    };
    for_each_chunk(chunks, buffers_->single, encode);
    for (std::size_t c = 0; c < chunks; ++c) {
      const hsize_t offset[2] = {written_ + c * kChunkRows, 0};
      check(H5Dwrite_chunk(dataset_.get(), H5P_DEFAULT, 0, offset, encoded[c].size(), encoded[c].data()),
            where_, "write a chunk of");
    }
    encoded.resize(1);  // keep one chunk's buffer, not a batch's
    written_ += rows;
  }

  DatasetHandle dataset_;
  int cols_ = 1;
  Where where_;
  std::shared_ptr<EncodeBuffers> buffers_;
  std::vector<T> buffer_;
  std::size_t buffered_ = 0;
  std::uint64_t written_ = 0;
};

}  // namespace

// --- the open file -------------------------------------------------------------------------------

namespace detail {

//! One open bank file, shared by the Bank and the writers and readers it handed out (so a reader may
//! outlive its Bank object).
struct OpenBank {
  std::filesystem::path path;
  std::string name;
  OpenMode mode = OpenMode::ReadOnly;
  WriterLock lock;  // held for ReadWrite
  FileHandle file;
  std::set<std::string> writing;  // ids of this process's open SubjectWriters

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
    if (handle && ::fsync(*static_cast<int*>(handle)) != 0)
      throw StoreError(name + ": cannot fsync after writing " + object + ": " + std::strerror(errno));
    hold_end_of_allocation(where);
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
  //! (and are ignored on close), the bank stays as of the last successful flush.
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
  }
  bool sealed = false;

  ~OpenBank() {
    // Closing would flush the cache through the read-only descriptor and fail halfway (HDF5 1.10
    // then crashes at exit): a sealed file is left to the operating system to close.
    if (sealed) file.release();
  }
};

}  // namespace detail

namespace {

//! File access for writers: keep all metadata in the cache until an explicit flush, so that what is
//! on disk stays the state of the last flush while a subject streams in (docs/bank-format.md,
//! "Crash safety"). HDF5 requires automatic resizing off to disable evictions.
PlistHandle writer_fapl(const Where& where) {
  PlistHandle fapl(H5Pcreate(H5P_FILE_ACCESS), where, "prepare to open");
  H5AC_cache_config_t config{};
  config.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  check(H5Pget_mdc_config(fapl.get(), &config), where, "prepare to open");
  config.evictions_enabled = false;
  config.incr_mode = H5C_incr__off;
  config.flash_incr_mode = H5C_flash_incr__off;
  config.decr_mode = H5C_decr__off;
  config.set_initial_size = true;
  config.min_size = 1u << 20;
  config.initial_size = 32u << 20;
  config.max_size = 128u << 20;  // H5C__MAX_MAX_CACHE_SIZE; without evictions it is not a hard bound
  check(H5Pset_mdc_config(fapl.get(), &config), where, "prepare to open");
  // Object headers v2 (with checksums), compact/dense link storage; readable by HDF5 >= 1.8.
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), where, "prepare to open");
  // HDF5's own lock (an flock on the .h5 itself, held while open) is off: the sidecar writer lock
  // excludes other writers, readers must not be blocked by a writer, and HDF5 refuses to open one
  // file twice in a process with different locking settings (a reader beside a writer).
  check(H5Pset_file_locking(fapl.get(), false, true), where, "prepare to open");
  return fapl;
}

//! File access for readers: no HDF5 file lock, so a bank can be read while a writer has it open
//! (readers see the state of the writer's last flush). HDF5_USE_FILE_LOCKING in the environment
//! overrides this setting (docs/bank-format.md, "Locking").
PlistHandle reader_fapl(const Where& where) {
  PlistHandle fapl(H5Pcreate(H5P_FILE_ACCESS), where, "prepare to open");
  check(H5Pset_file_locking(fapl.get(), false, true), where, "prepare to open");
  return fapl;
}

void validate_template(const TemplateRecord& tmpl, const std::string& bank) {
  const std::string what = "template for bank " + bank;
  check_finite(tmpl.mesh.vertices, what);
  check_indices(tmpl.mesh.faces, tmpl.mesh.vertices.size(), what);
  if (tmpl.landmark_names.size() != tmpl.landmark_vertices.size())
    throw InvalidInput(what + ": " + std::to_string(tmpl.landmark_names.size()) + " landmark names but " +
                       std::to_string(tmpl.landmark_vertices.size()) + " landmark vertices");
  for (std::uint32_t v : tmpl.landmark_vertices)
    if (v >= tmpl.mesh.vertices.size())
      throw InvalidInput(what + ": landmark vertex " + std::to_string(v) + " is not a template vertex");
}

void check_bank_identity(hid_t file, const std::string& name) {
  const Where where{name, "/"};
  if (check_tri(H5Aexists(file, "format"), where, "read attribute 'format' of") == 0)
    throw StoreError(name + " is an HDF5 file but not a skinbank bank (no root attribute 'format')");
  const std::string format = read_string_attribute(file, "format", where);
  if (format != kFormatName)
    throw StoreError(name + " is an HDF5 file but not a skinbank bank (format is '" + format +
                     "', expected '" + kFormatName + "')");
  const auto version = read_scalar_attribute<std::int32_t>(file, "layout_version", where);
  if (version > kLayoutVersion)
    throw StoreError("bank " + name + " has layout_version " + std::to_string(version) +
                     ", newer than this skinbank reads (" + std::to_string(kLayoutVersion) +
                     "); upgrade skinbank");
  if (version < 1)
    throw StoreError("bank " + name + " has an invalid layout_version " + std::to_string(version));
  for (const char* group : {"template", "subjects"})
    if (!link_exists(file, group, where))
      throw StoreError("bank " + name + " is damaged: /" + group + " is missing");
}

//! Parses "<id>.<pid>.old" (a subject moved aside by a replacing commit) into id; empty otherwise.
std::string replaced_subject_id(const std::string& staging_name) {
  constexpr std::string_view suffix = ".old";
  if (staging_name.size() <= suffix.size() || !staging_name.ends_with(suffix)) return {};
  std::string rest = staging_name.substr(0, staging_name.size() - suffix.size());
  const auto dot = rest.rfind('.');
  if (dot == std::string::npos || dot + 1 == rest.size()) return {};
  if (!std::all_of(rest.begin() + long(dot) + 1, rest.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return {};
  return rest.substr(0, dot);
}

//! Removes what crashed or failed writers left in /staging. Runs under the writer lock, so nobody
//! else is writing. A "<id>.<pid>.old" whose /subjects/<id> is missing can only come from a crash
//! in the middle of a replacing commit's final flush; it is moved back rather than lost.
void clean_staging(OpenBank& bank) {
  const hid_t file = bank.file.get();
  const Where where = bank.at("/staging");
  if (!link_exists(file, "staging", where)) {
    create_group(file, "staging", where);
    bank.flush_durable("/staging");
    return;
  }
  std::vector<std::string> leftovers;
  try {
    GroupHandle staging = open_group(file, "staging", where);
    leftovers = link_names(staging.get(), where);
  } catch (const StoreError&) {
    // A damaged /staging (torn by a crash during a flush) holds nothing a reader needs: drop it whole.
    check(H5Ldelete(file, "staging", H5P_DEFAULT), where, "remove damaged");
    create_group(file, "staging", where);
    bank.flush_durable("/staging");
    return;
  }
  if (leftovers.empty()) return;
  for (const std::string& name : leftovers) {
    const std::string from = "/staging/" + name;
    const std::string id = replaced_subject_id(name);
    if (!id.empty() && valid_subject_id(id) && !link_exists(file, subject_path(id), where)) {
      check(H5Lmove(file, from.c_str(), file, subject_path(id).c_str(), H5P_DEFAULT, H5P_DEFAULT),
            bank.at(from), "restore");
    } else {
      check(H5Ldelete(file, from.c_str(), H5P_DEFAULT), bank.at(from), "remove stale");
    }
  }
  // Flush before any new raw data: HDF5 may hand the freed space to the next subject's chunks, and
  // the on-disk metadata must not point there any more (docs/bank-format.md).
  bank.flush_durable("/staging");
}

std::shared_ptr<OpenBank> open_file(const std::filesystem::path& path, OpenMode mode, WriterLock lock) {
  silence_hdf5_errors();
  auto bank = std::make_shared<OpenBank>();
  bank->path = path;
  bank->name = path.string();
  bank->mode = mode;
  bank->lock = std::move(lock);
  const Where where = bank->at("");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw StoreError("bank " + bank->name + " does not exist");
  if (!std::filesystem::is_regular_file(path, ec))
    throw StoreError("bank " + bank->name + " is not a regular file");
  if (mode == OpenMode::ReadWrite && !bank->lock.held()) bank->lock = WriterLock::acquire(path);

  PlistHandle fapl = mode == OpenMode::ReadWrite ? writer_fapl(where) : reader_fapl(where);
  const hid_t id =
      H5Fopen(bank->name.c_str(), mode == OpenMode::ReadWrite ? H5F_ACC_RDWR : H5F_ACC_RDONLY, fapl.get());
  if (id < 0) {
    std::string why;
    try {
      fail(where, "open bank");
    } catch (const StoreError& e) {
      why = e.what();
    }
    if (H5Fis_hdf5(bank->name.c_str()) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      throw StoreError(bank->name + " is not a skinbank bank: it is not an HDF5 file");
    }
    if (why.find("unable to lock file") != std::string::npos)
      throw StoreError("bank " + bank->name + " is locked by another HDF5 program (" + why + ")");
    throw StoreError(why);
  }
  bank->file = FileHandle(id, where, "open bank");
  check_bank_identity(bank->file.get(), bank->name);
  if (mode == OpenMode::ReadWrite) {
    // The flush cuts off what a killed writer left past the end of allocation (its chunks, the
    // preallocated slack) before the end is held, so that space is written over, not kept.
    check(H5Fflush(bank->file.get(), H5F_SCOPE_GLOBAL), where, "flush");
    bank->hold_end_of_allocation(where);
    clean_staging(*bank);
  }
  return bank;
}

}  // namespace

// --- Bank ----------------------------------------------------------------------------------------

struct Bank::Impl {
  std::shared_ptr<OpenBank> bank;
};

Bank::Bank(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Bank::~Bank() = default;
Bank::Bank(Bank&&) noexcept = default;
Bank& Bank::operator=(Bank&&) noexcept = default;

struct WriteLock::Impl {
  WriterLock lock;
  std::filesystem::path bank;
};
WriteLock::WriteLock(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WriteLock::~WriteLock() = default;
WriteLock::WriteLock(WriteLock&&) noexcept = default;
WriteLock& WriteLock::operator=(WriteLock&&) noexcept = default;
WriteLock WriteLock::acquire(const std::filesystem::path& bank) {
  return WriteLock(std::make_unique<Impl>(Impl{WriterLock::acquire(bank), bank}));
}


Bank Bank::open(const std::filesystem::path& path, OpenMode mode) {
  return Bank(std::make_unique<Impl>(Impl{open_file(path, mode, WriterLock{})}));
}

Bank Bank::open(const std::filesystem::path& path, WriteLock lock) {
  if (!lock.impl_ || lock.impl_->bank != path)
    throw InvalidInput("bank " + path.string() + ": the write lock given was taken for another bank");
  return Bank(std::make_unique<Impl>(Impl{open_file(path, OpenMode::ReadWrite, std::move(lock.impl_->lock))}));
}

Bank Bank::create(const std::filesystem::path& path, const TemplateRecord& tmpl) {
  return create(path, tmpl, WriteLock::acquire(path));
}

Bank Bank::create(const std::filesystem::path& path, const TemplateRecord& tmpl, WriteLock write_lock) {
  silence_hdf5_errors();
  const std::string name = path.string();
  validate_template(tmpl, name);
  std::error_code ec;
  if (!write_lock.impl_ || write_lock.impl_->bank != path)
    throw InvalidInput("bank " + name + ": the write lock given was taken for another bank");
  WriterLock lock = std::move(write_lock.impl_->lock);
  if (std::filesystem::exists(path, ec)) throw StoreError("bank " + name + " already exists");

  // Built under a temporary name and renamed into place, so a crash never leaves a half-made bank
  // under the real name.
  const std::filesystem::path temporary = name + ".creating." + std::to_string(::getpid());
  std::filesystem::remove(temporary, ec);
  try {
    const Where where{name, "/"};
    PlistHandle fapl = writer_fapl(where);
    FileHandle file(H5Fcreate(temporary.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get()), where,
                    "create bank");
    const hid_t root = file.get();
    write_string_attribute(root, "format", kFormatName, where);
    write_scalar_attribute<std::int32_t>(root, "layout_version", kLayoutVersion, where);
    write_string_attribute(root, "tool_version", SKINBANK_VERSION, where);
    write_string_attribute(root, "created_utc", utc_now_iso8601(), where);

    const Where tw{name, "/template"};
    GroupHandle group = create_group(root, "template", tw);
    write_string_attribute(group.get(), "source", tmpl.source, tw);
    write_whole<float>(group.get(), "vertices", floats(tmpl.mesh.vertices), tmpl.mesh.vertices.size(), 3,
                       {name, "/template/vertices"});
    write_whole<std::uint32_t>(group.get(), "faces", indices(tmpl.mesh.faces), tmpl.mesh.faces.size(), 3,
                               {name, "/template/faces"});
    write_string_dataset(group.get(), "landmark_names", tmpl.landmark_names,
                         {name, "/template/landmark_names"});
    write_whole<std::uint32_t>(group.get(), "landmark_vertices", tmpl.landmark_vertices.data(),
                               tmpl.landmark_vertices.size(), 1, {name, "/template/landmark_vertices"});
    group.reset();
    create_group(root, "subjects", {name, "/subjects"});
    create_group(root, "staging", {name, "/staging"});
    file.close(where, "finish writing");

    const int fd = ::open(temporary.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0 || ::fsync(fd) != 0) {
      if (fd >= 0) ::close(fd);
      throw StoreError("bank " + name + ": cannot fsync " + temporary.string() + ": " + std::strerror(errno));
    }
    ::close(fd);
    // link() refuses to replace an existing file, unlike rename().
    if (::link(temporary.c_str(), path.c_str()) != 0) {
      const int err = errno;
      if (err == EEXIST) throw StoreError("bank " + name + " already exists");
      if (::rename(temporary.c_str(), path.c_str()) != 0)
        throw StoreError("bank " + name + ": cannot move " + temporary.string() +
                         " into place: " + std::strerror(errno));
    }
    std::filesystem::remove(temporary, ec);
  } catch (...) {
    std::filesystem::remove(temporary, ec);
    throw;
  }
  return Bank(std::make_unique<Impl>(Impl{open_file(path, OpenMode::ReadWrite, std::move(lock))}));
}

Bank Bank::open_or_create(const std::filesystem::path& path, const TemplateRecord& tmpl) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) return open(path, OpenMode::ReadWrite);
  return create(path, tmpl);
}

const std::filesystem::path& Bank::path() const { return impl_->bank->path; }

TemplateRecord Bank::read_template() const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  const Where where = b.at("/template");
  GroupHandle group = open_group(b.file.get(), "template", where);
  TemplateRecord t;
  t.source = read_string_attribute(group.get(), "source", where);
  t.mesh.vertices = read_whole<Vec3f, float>(group.get(), "vertices", 3, b.at("/template/vertices"));
  t.mesh.faces = read_whole<Tri, std::uint32_t>(group.get(), "faces", 3, b.at("/template/faces"));
  t.landmark_names = read_string_dataset(group.get(), "landmark_names", b.at("/template/landmark_names"));
  t.landmark_vertices = read_whole<std::uint32_t, std::uint32_t>(group.get(), "landmark_vertices", 1,
                                                                 b.at("/template/landmark_vertices"));
  try {
    validate_template(t, b.name);
  } catch (const InvalidInput& e) {
    throw StoreError(std::string(e.what()) + " (damaged bank)");
  }
  return t;
}

std::vector<std::string> Bank::list() const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_group(b.file.get(), "subjects", b.at("/subjects"));
  std::vector<std::string> ids = link_names(group.get(), b.at("/subjects"));
  std::sort(ids.begin(), ids.end());
  return ids;
}

bool Bank::contains(const std::string& id) const {
  silence_hdf5_errors();
  if (!valid_subject_id(id)) return false;
  const OpenBank& b = *impl_->bank;
  return link_exists(b.file.get(), subject_path(id), b.at(subject_path(id)));
}

namespace {
// --- landmarks -----------------------------------------------------------------------------------

std::string landmark_problem(const LandmarkRecord& l) {
  if (l.names.size() != l.positions.size())
    return std::to_string(l.names.size()) + " names but " + std::to_string(l.positions.size()) + " positions";
  for (std::size_t i = 0; i < l.positions.size(); ++i)
    if (!is_finite(l.positions[i])) return "position of '" + l.names[i] + "' is not finite";
  if (!l.image_points.empty() && l.image_points.size() != 68) return "the image points are not 68";
  if (l.image_hit.size() != l.image_points.size()) return "the image points and their hit flags differ in count";
  for (std::size_t i = 0; i < l.image_points.size(); ++i)
    if (!is_finite(l.image_points[i]) || l.image_hit[i] > 1) return "image point " + std::to_string(i) + " is not valid";
  return {};
}

void write_landmarks(hid_t subject, const LandmarkRecord& l, const Where& where) {
  GroupHandle group = create_group(subject, "landmarks", where);
  write_string_dataset(group.get(), "names", l.names, where);
  write_whole<float>(group.get(), "positions", floats(l.positions), l.positions.size(), 3, where);
  if (!l.image_points.empty()) {
    write_whole<float>(group.get(), "image_points", floats(l.image_points), l.image_points.size(), 3, where);
    write_whole<std::uint8_t>(group.get(), "image_hit", l.image_hit.data(), l.image_hit.size(), 1, where);
  }
}

GroupHandle open_subject_group(const OpenBank& b, const std::string& id) {
  require_valid_id(id, b.name);
  const Where where = b.at(subject_path(id));
  if (!link_exists(b.file.get(), subject_path(id), where))
    throw StoreError("subject '" + id + "' not found in bank " + b.name);
  return open_group(b.file.get(), subject_path(id), where);
}
}  // namespace

SubjectInfo Bank::info(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  return read_info(group.get(), b.at(subject_path(id)));
}

std::vector<Vec3f> Bank::base_vertices(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  return read_whole<Vec3f, float>(group.get(), "base/vertices", 3, b.at(subject_path(id) + "/base/vertices"));
}

LandmarkRecord Bank::landmarks(const std::string& id) const {
  LandmarkRecord l;
  const OpenBank& b = *impl_->bank;
  const std::string object = subject_path(id);
  const auto at = [&](const char* name) { return b.at(object + "/landmarks" + name); };
  GroupHandle subject = open_subject_group(b, id);
  if (!link_exists(subject.get(), "landmarks", at(""))) return l;
  GroupHandle group = open_group(subject.get(), "landmarks", at(""));
  l.names = read_string_dataset(group.get(), "names", at("/names"));
  l.positions = read_whole<Vec3f, float>(group.get(), "positions", 3, at("/positions"));
  if (link_exists(group.get(), "image_points", at(""))) {
    l.image_points = read_whole<Vec3f, float>(group.get(), "image_points", 3, at("/image_points"));
    l.image_hit = read_whole<std::uint8_t, std::uint8_t>(group.get(), "image_hit", 1, at("/image_hit"));
  }
  if (const std::string problem = landmark_problem(l); !problem.empty())
    throw StoreError(b.name + ": " + object + "/landmarks: " + problem + " (damaged bank)");
  return l;
}

void Bank::remove(const std::string& id) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  if (b.mode != OpenMode::ReadWrite)
    throw StoreError("bank " + b.name + " is open read-only; cannot remove '" + id + "'");
  open_subject_group(b, id).reset();
  check(H5Ldelete(b.file.get(), subject_path(id).c_str(), H5P_DEFAULT), b.at(subject_path(id)), "remove");
  b.flush_durable(subject_path(id));
}

namespace {

// --- correction record ---------------------------------------------------------------------------

//! What is wrong with a correction record of a subject with `vertex_count` vertices, `unmapped`
//! unmapped ones and `domain_triangles` domain triangles (0 = unknown); empty when nothing is.
std::string unmapped_row_problem(std::uint8_t covered, std::uint32_t cluster, std::uint64_t clusters, std::uint64_t row) {
  if (covered > 1) return "unmapped_covered row " + std::to_string(row) + " is not 0 or 1";
  if (cluster != CorrectionRecord::kOutside && cluster >= clusters)
    return "unmapped_cluster row " + std::to_string(row) + " names a cluster out of range";
  if ((cluster == CorrectionRecord::kOutside) == (covered == 1))
    return "unmapped_cluster row " + std::to_string(row) + " disagrees with unmapped_covered";
  return {};
}

//! What is wrong with a correction record (empty when nothing is). With `deferred`, the per-unmapped
//! rows are not in the record (checked as they are written or read).
std::string correction_problem(const CorrectionRecord& c, std::uint64_t vertex_count, std::uint64_t unmapped,
                               std::uint64_t domain_triangles, bool deferred = false) {
  const std::size_t centers = c.center_vertex.size();
  if (!deferred && (c.unmapped_covered.size() != unmapped || c.unmapped_cluster.size() != unmapped))
    return "unmapped_covered/unmapped_cluster have " + std::to_string(c.unmapped_covered.size()) + "/" +
           std::to_string(c.unmapped_cluster.size()) + " rows, expected " + std::to_string(unmapped);
  if (c.center_position.size() != centers || c.center_tuple.size() != centers)
    return "center_vertex, center_position and center_triangle/center_uvd differ in length";
  if (c.cluster_start.empty() || c.cluster_start.front() != 0 || c.cluster_start.back() != c.cluster_centers.size())
    return "cluster_start does not run from 0 to the length of cluster_centers";
  for (std::size_t i = 1; i < c.cluster_start.size(); ++i)
    if (c.cluster_start[i] < c.cluster_start[i - 1]) return "cluster_start decreases at row " + std::to_string(i);
  const std::uint64_t clusters = c.cluster_start.size() - 1;
  for (std::size_t i = 0; i < (deferred ? 0 : unmapped); ++i)
    if (std::string p = unmapped_row_problem(c.unmapped_covered[i], c.unmapped_cluster[i], clusters, i); !p.empty())
      return p;
  for (std::uint32_t r : c.cluster_centers)
    if (r >= centers) return "cluster_centers holds a row out of range";
  for (std::uint32_t r : c.outside_centers)
    if (r >= centers) return "outside_centers holds a row out of range";
  for (std::size_t i = 0; i < centers; ++i) {
    if (c.center_vertex[i] >= vertex_count || (i > 0 && c.center_vertex[i] <= c.center_vertex[i - 1]))
      return "center_vertex row " + std::to_string(i) + " is out of range or not increasing";
    const SkinTuple& t = c.center_tuple[i];
    if (!t.mapped() || (domain_triangles > 0 && t.triangle >= domain_triangles))
      return "center_triangle row " + std::to_string(i) + " is not a domain triangle";
    if (!std::isfinite(t.u) || !std::isfinite(t.v) || !std::isfinite(t.d) || !is_finite(c.center_position[i]))
      return "center row " + std::to_string(i) + " is not finite";
  }
  return {};
}

}  // namespace

// --- SubjectWriter -------------------------------------------------------------------------------

struct SubjectWriter::Impl {
  std::shared_ptr<OpenBank> bank;
  SubjectInfo info;  // from the header; vertex_count bounds append_skin
  bool replace = false;
  std::string object;  // "/subjects/<id>", the path it gets at commit (for messages)
  std::string aside;   // "/staging/<id>.<pid>.old", where commit moves a subject being replaced
  GroupHandle group;   // anonymous (linked nowhere) until commit
  RowAppender<std::uint32_t> triangle;
  RowAppender<float> uvd;
  RowAppender<std::uint8_t> mapped;
  RowAppender<std::uint32_t> unmapped_vertex;
  RowAppender<float> unmapped_position;
  RowAppender<std::uint32_t> faces;
  std::uint64_t tuples = 0;
  std::uint64_t mapped_tuples = 0;
  std::uint64_t unmapped_tuples = 0;
  std::uint64_t face_rows = 0;
  bool correction_written = false;
  bool two_stage_written = false;
  bool committed = false;
  bool failed = false;

  std::string subject() const { return "subject '" + info.id + "' of bank " + bank->name; }
  void require_open() const {
    if (committed) throw StoreError(subject() + ": the writer was already committed");
    if (failed) throw StoreError(subject() + ": an earlier write failed; the subject cannot be committed");
  }
  //! Writes the skin's last partial chunks and frees their row buffers (idempotent).
  void finish_skin() {
    triangle.finish();
    uvd.finish();
    mapped.finish();
    unmapped_vertex.finish();
    unmapped_position.finish();
  }
  void close_datasets() {
    triangle.close();
    uvd.close();
    mapped.close();
    unmapped_vertex.close();
    unmapped_position.close();
    faces.close();
  }
  bool registered = false;  // info.id is in bank->writing
  ~Impl() {
    if (registered) bank->writing.erase(info.id);
  }
};

SubjectWriter::SubjectWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SubjectWriter::SubjectWriter(SubjectWriter&&) noexcept = default;

SubjectWriter::~SubjectWriter() {
  if (!impl_ || impl_->committed) return;
  // Not committed (an exception, or the caller gave up): closing the anonymous group, linked
  // nowhere, makes HDF5 delete it and everything in it. Nothing on disk ever referred to it, so
  // there is nothing to flush. Errors cannot leave a destructor.
  try {
    impl_->close_datasets();
    impl_->group.reset();
  } catch (...) {
  }
}

void SubjectWriter::append_skin(std::span<const SkinTuple> tuples,
                                std::span<const Vec3f> unmapped_positions) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  if (tuples.size() > w.info.vertex_count - w.tuples)
    throw StoreError(w.subject() + ": append_skin would bring the skin to " +
                     std::to_string(w.tuples + tuples.size()) + " tuples, more than vertex_count " +
                     std::to_string(w.info.vertex_count));
  std::size_t unmapped = 0;
  for (const SkinTuple& t : tuples) {
    if (!t.mapped()) {
      ++unmapped;
    } else if (!std::isfinite(t.u) || !std::isfinite(t.v) || !std::isfinite(t.d)) {
      throw InvalidInput(w.subject() + ": skin tuple of vertex " +
                         std::to_string(w.tuples + std::size_t(&t - tuples.data())) + " is not finite");
    }
  }
  if (unmapped != unmapped_positions.size())
    throw StoreError(w.subject() + ": append_skin got " + std::to_string(unmapped) + " unmapped tuples but " +
                     std::to_string(unmapped_positions.size()) + " unmapped positions");
  check_finite(unmapped_positions, w.subject() + ": unmapped positions");

  try {
    std::size_t done = 0;
    while (done < tuples.size()) {
      // The three skin appenders advance in lockstep (same chunk boundaries).
      std::span<std::uint32_t> tri = w.triangle.room(tuples.size() - done);
      const std::size_t n = tri.size();
      std::span<float> uvd = w.uvd.room(n);
      std::span<std::uint8_t> flag = w.mapped.room(n);
      for (std::size_t i = 0; i < n; ++i) {
        const SkinTuple& t = tuples[done + i];
        tri[i] = t.triangle;
        uvd[3 * i] = t.u;
        uvd[3 * i + 1] = t.v;
        uvd[3 * i + 2] = t.d;
        flag[i] = t.mapped() ? 1 : 0;
        if (!t.mapped()) {
          const std::uint32_t vertex = std::uint32_t(w.tuples + done + i);
          w.unmapped_vertex.append(&vertex, 1);
        }
      }
      w.triangle.advance(n);
      w.uvd.advance(n);
      w.mapped.advance(n);
      done += n;
    }
    w.unmapped_position.append(floats(unmapped_positions), unmapped_positions.size());
  } catch (...) {
    w.failed = true;
    w.bank->seal();
    throw;
  }
  w.tuples += tuples.size();
  w.unmapped_tuples += unmapped;
  w.mapped_tuples += tuples.size() - unmapped;
}

void SubjectWriter::append_faces(std::span<const Tri> faces) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  check_indices(faces, w.info.vertex_count, w.subject(), w.face_rows);
  try {
    // With every skin tuple appended, the skin's last partial chunks are written now and their row
    // buffers (2 MiB) freed, rather than held through the faces until commit.
    if (w.tuples == w.info.vertex_count) w.finish_skin();
    w.faces.append(indices(faces), faces.size());
  } catch (...) {
    w.failed = true;
    w.bank->seal();
    throw;
  }
  w.face_rows += faces.size();
}

namespace {

//! Small whole-written tuple lists (correction centres, simplified-model tuples) as two datasets: the
//! triangle ids and the (u, v, d) rows, as the skin itself is stored.
void write_tuples(hid_t h, const char* triangle_name, const char* uvd_name, std::span<const SkinTuple> tuples,
                  const std::string& object, const OpenBank& b) {
  std::vector<std::uint32_t> tri(tuples.size());
  std::vector<float> uvd(3 * tuples.size());
  for (std::size_t i = 0; i < tuples.size(); ++i) {
    tri[i] = tuples[i].triangle;
    uvd[3 * i] = tuples[i].u;
    uvd[3 * i + 1] = tuples[i].v;
    uvd[3 * i + 2] = tuples[i].d;
  }
  write_whole<std::uint32_t>(h, triangle_name, tri.data(), tri.size(), 1, b.at(object + "/" + triangle_name));
  write_whole<float>(h, uvd_name, uvd.data(), tuples.size(), 3, b.at(object + "/" + uvd_name));
}

void write_correction_group(hid_t parent, const std::string& object, const CorrectionRecord& c, std::uint64_t unmapped,
                            const OpenBank& b) {
  const auto at = [&](const char* name) { return b.at(object + "/" + name); };
  GroupHandle g = create_group(parent, "correction", b.at(object));
  const hid_t h = g.get();
  write_scalar_attribute<std::uint32_t>(h, "neighbours", c.neighbours, b.at(object));
  if (c.unmapped_rows) {
    // Made chunk by chunk, checked and written as they come.
    DatasetHandle covered = create_dataset<std::uint8_t>(h, "unmapped_covered", unmapped, 1, false, at("unmapped_covered"));
    DatasetHandle cluster = create_dataset<std::uint32_t>(h, "unmapped_cluster", unmapped, 1, false, at("unmapped_cluster"));
    const std::uint64_t clusters = c.cluster_start.empty() ? 0 : c.cluster_start.size() - 1;
    std::vector<std::uint8_t> cv;
    std::vector<std::uint32_t> cl;
    for (std::uint64_t first = 0; first < unmapped; first += kChunkRows) {
      const std::size_t n = std::size_t(std::min<std::uint64_t>(kChunkRows, unmapped - first));
      cv.assign(n, 0);
      cl.assign(n, 0);
      c.unmapped_rows(first, cv, cl);
      for (std::size_t i = 0; i < n; ++i)
        if (const std::string p = unmapped_row_problem(cv[i], cl[i], clusters, first + i); !p.empty())
          throw InvalidInput(object + ": " + p);
      write_rows<std::uint8_t>(covered.get(), first, n, 1, cv.data(), at("unmapped_covered"));
      write_rows<std::uint32_t>(cluster.get(), first, n, 1, cl.data(), at("unmapped_cluster"));
    }
    covered.close(at("unmapped_covered"), "write");
    cluster.close(at("unmapped_cluster"), "write");
  } else {
    write_whole<std::uint8_t>(h, "unmapped_covered", c.unmapped_covered.data(), c.unmapped_covered.size(), 1,
                              at("unmapped_covered"));
    write_whole<std::uint32_t>(h, "unmapped_cluster", c.unmapped_cluster.data(), c.unmapped_cluster.size(), 1,
                               at("unmapped_cluster"));
  }
  write_whole<std::uint64_t>(h, "cluster_start", c.cluster_start.data(), c.cluster_start.size(), 1,
                             at("cluster_start"));
  write_whole<std::uint32_t>(h, "cluster_centers", c.cluster_centers.data(), c.cluster_centers.size(), 1,
                             at("cluster_centers"));
  write_whole<std::uint32_t>(h, "outside_centers", c.outside_centers.data(), c.outside_centers.size(), 1,
                             at("outside_centers"));
  write_whole<std::uint32_t>(h, "center_vertex", c.center_vertex.data(), c.center_vertex.size(), 1,
                             at("center_vertex"));
  write_whole<float>(h, "center_position", floats(c.center_position), c.center_position.size(), 3,
                     at("center_position"));
  write_tuples(h, "center_triangle", "center_uvd", c.center_tuple, object, b);
}

//! Reads a correction group; its consistency is checked by the caller.
CorrectionRecord read_correction_group(hid_t parent, const std::string& object, const OpenBank& b,
                                       CorrectionRows rows = CorrectionRows::Whole, std::uint64_t unmapped = 0) {
  GroupHandle g = open_group(parent, "correction", b.at(object));
  const hid_t h = g.get();
  const auto at = [&](const char* name) { return b.at(object + "/" + name); };
  CorrectionRecord c;
  c.neighbours = read_scalar_attribute<std::uint32_t>(h, "neighbours", b.at(object));
  if (rows == CorrectionRows::Whole) {
    c.unmapped_covered = read_whole<std::uint8_t, std::uint8_t>(h, "unmapped_covered", 1, at("unmapped_covered"));
    c.unmapped_cluster = read_whole<std::uint32_t, std::uint32_t>(h, "unmapped_cluster", 1, at("unmapped_cluster"));
  } else {
    for (const char* name : {"unmapped_covered", "unmapped_cluster"}) {
      DatasetHandle ds = open_dataset(h, name, at(name));
      const hsize_t n = std::string(name) == "unmapped_covered" ? dataset_rows<std::uint8_t>(ds.get(), 1, at(name))
                                                                : dataset_rows<std::uint32_t>(ds.get(), 1, at(name));
      if (n != unmapped)
        throw StoreError(b.name + ": " + object + "/" + name + " has " + std::to_string(n) + " rows, expected " +
                         std::to_string(unmapped) + " (damaged bank)");
    }
  }
  c.cluster_start = read_whole<std::uint64_t, std::uint64_t>(h, "cluster_start", 1, at("cluster_start"));
  c.cluster_centers = read_whole<std::uint32_t, std::uint32_t>(h, "cluster_centers", 1, at("cluster_centers"));
  c.outside_centers = read_whole<std::uint32_t, std::uint32_t>(h, "outside_centers", 1, at("outside_centers"));
  c.center_vertex = read_whole<std::uint32_t, std::uint32_t>(h, "center_vertex", 1, at("center_vertex"));
  c.center_position = read_whole<Vec3f, float>(h, "center_position", 3, at("center_position"));
  const std::vector<std::uint32_t> tri =
      read_whole<std::uint32_t, std::uint32_t>(h, "center_triangle", 1, at("center_triangle"));
  const std::vector<Vec3f> uvd = read_whole<Vec3f, float>(h, "center_uvd", 3, at("center_uvd"));
  if (tri.size() != uvd.size())
    throw StoreError(b.name + ": " + object + ": center_triangle and center_uvd differ in length (damaged bank)");
  c.center_tuple.resize(tri.size());
  for (std::size_t i = 0; i < tri.size(); ++i) c.center_tuple[i] = {tri[i], uvd[i].x, uvd[i].y, uvd[i].z};
  return c;
}

//! What is wrong with a two-stage record (empty when nothing is); base_domain_triangles 0 = unknown.
std::string two_stage_problem(const TwoStageRecord& t, std::uint64_t base_domain_triangles) {
  const std::size_t n = t.simplified.vertices.size();
  if (t.levels > 3) return "levels " + std::to_string(t.levels) + " is outside [0, 3]";
  if (t.tuples.size() != n) return "simplified tuples and vertices differ in length";
  if (t.simplified.faces.empty()) return "the simplified model has no faces";
  for (const Tri& f : t.simplified.faces)
    for (std::uint32_t i : f)
      if (i >= n) return "a simplified face index is out of range";
  std::uint64_t unmapped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_finite(t.simplified.vertices[i])) return "simplified vertex " + std::to_string(i) + " is not finite";
    const SkinTuple& s = t.tuples[i];
    if (!s.mapped()) {
      ++unmapped;
    } else if ((base_domain_triangles > 0 && s.triangle >= base_domain_triangles) || !std::isfinite(s.u) ||
               !std::isfinite(s.v) || !std::isfinite(s.d)) {
      return "simplified tuple " + std::to_string(i) + " is out of range or not finite";
    }
  }
  const std::string c = correction_problem(t.correction, n, unmapped, base_domain_triangles);
  return c.empty() ? c : "correction: " + c;
}

}  // namespace

void SubjectWriter::write_correction(const CorrectionRecord& c) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  if (w.correction_written) throw StoreError(w.subject() + ": the correction data was already written");
  if (w.tuples != w.info.vertex_count)
    throw StoreError(w.subject() + ": write_correction before all " + std::to_string(w.info.vertex_count) +
                     " skin tuples were appended");
  if (c.unmapped_rows && (!c.unmapped_covered.empty() || !c.unmapped_cluster.empty()))
    throw InvalidInput(w.subject() + ": correction data: both whole rows and a row function");
  if (const std::string problem =
          correction_problem(c, w.info.vertex_count, w.unmapped_tuples, 0, bool(c.unmapped_rows));
      !problem.empty())
    throw InvalidInput(w.subject() + ": correction data: " + problem);
  try {
    write_correction_group(w.group.get(), w.object + "/correction", c, w.unmapped_tuples, *w.bank);
  } catch (...) {
    w.failed = true;
    w.bank->seal();  // a failed write (full disk): nothing more may reach the file (OpenBank::seal)
    throw;
  }
  w.correction_written = true;
}

void SubjectWriter::write_two_stage(const TwoStageRecord& t) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  if (w.two_stage_written) throw StoreError(w.subject() + ": the two-stage data was already written");
  if (const std::string problem = two_stage_problem(t, 0); !problem.empty())
    throw InvalidInput(w.subject() + ": two-stage data: " + problem);
  const OpenBank& b = *w.bank;
  const std::string object = w.object + "/two_stage";
  const auto at = [&](const char* name) { return b.at(object + "/" + name); };
  try {
    GroupHandle g = create_group(w.group.get(), "two_stage", b.at(object));
    const hid_t h = g.get();
    write_scalar_attribute<std::uint32_t>(h, "levels", t.levels, b.at(object));
    write_whole<float>(h, "vertices", floats(t.simplified.vertices), t.simplified.vertices.size(), 3, at("vertices"));
    write_whole<std::uint32_t>(h, "faces", indices(t.simplified.faces), t.simplified.faces.size(), 3, at("faces"));
    write_tuples(h, "triangle", "uvd", t.tuples, object, b);
    write_correction_group(h, object + "/correction", t.correction, t.correction.unmapped_covered.size(), b);
  } catch (...) {
    w.failed = true;
    w.bank->seal();  // as in write_correction
    throw;
  }
  w.two_stage_written = true;
}

void SubjectWriter::commit(const SubjectInfo& final_info) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  const auto mismatch = [&](const std::string& what, std::uint64_t stated, std::uint64_t written) {
    throw StoreError(w.subject() + ": " + what + " is " + std::to_string(stated) + " but " +
                     std::to_string(written) + " were appended; not committed");
  };
  if (final_info.id != w.info.id)
    throw StoreError(w.subject() + ": commit with a different id '" + final_info.id + "'");
  if (final_info.vertex_count != w.tuples) mismatch("vertex_count", final_info.vertex_count, w.tuples);
  if (final_info.mapped_count != w.mapped_tuples)
    mismatch("mapped_count", final_info.mapped_count, w.mapped_tuples);
  if (final_info.triangle_count != w.face_rows)
    mismatch("triangle_count", final_info.triangle_count, w.face_rows);
  if (final_info.covered_count < final_info.mapped_count ||
      final_info.covered_count > final_info.vertex_count)
    throw StoreError(w.subject() + ": covered_count " + std::to_string(final_info.covered_count) +
                     " must lie between mapped_count and vertex_count");

  OpenBank& b = *w.bank;
  const hid_t file = b.file.get();
  const std::string target = subject_path(w.info.id);
  const std::string& aside = w.aside;
  try {
    w.finish_skin();
    w.faces.finish();
    write_info(w.group.get(), final_info, b.at(w.object));
    w.close_datasets();
    // 1. Everything of the new subject on disk, still linked nowhere: a crash in this flush leaves
    //    unreferenced space, never a damaged link.
    b.flush_durable(w.object);

    // 2. Linking, in the metadata cache only until step 3. A link is never overwritten, so an old
    //    subject is first moved aside (not deleted: if linking the new one fails it is moved back).
    const bool had_old = link_exists(file, target, b.at(target));
    if (had_old && !w.replace)
      throw StoreError("subject '" + w.info.id + "' already exists in " + b.name + " (use --replace)");
    if (had_old)
      check(H5Lmove(file, target.c_str(), file, aside.c_str(), H5P_DEFAULT, H5P_DEFAULT), b.at(target),
            "move aside the subject being replaced");
    if (H5Olink(w.group.get(), file, target.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0) {
      try {
        fail(b.at(target), "link the new subject at");
      } catch (...) {
        if (had_old) H5Lmove(file, aside.c_str(), file, target.c_str(), H5P_DEFAULT, H5P_DEFAULT);
        throw;
      }
    }
    w.group.reset();
    if (had_old)
      check(H5Ldelete(file, aside.c_str(), H5P_DEFAULT), b.at(aside), "remove the replaced subject at");
    // 3. The only window where a crash can damage /subjects: HDF5 writes the changed metadata
    //    entries one by one (docs/bank-format.md, "Remaining risk").
    b.flush_durable(target);
  } catch (...) {
    w.failed = true;
    w.bank->seal();
    throw;
  }
  w.committed = true;
}

SubjectWriter Bank::begin_subject(const SubjectHeader& header, bool replace) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  const SubjectInfo& info = header.info;
  require_valid_id(info.id, b.name);
  if (b.mode != OpenMode::ReadWrite)
    throw StoreError("bank " + b.name + " is open read-only; cannot add subject '" + info.id + "'");
  const hid_t file = b.file.get();
  if (!replace && link_exists(file, subject_path(info.id), b.at(subject_path(info.id))))
    throw StoreError("subject '" + info.id + "' already exists in " + b.name + " (use --replace)");
  // Scan vertex indices are uint32 in faces and unmapped/vertex (0xffffffff is reserved).
  if (info.vertex_count >= SkinTuple::kUnmapped)
    throw InvalidInput("subject '" + info.id + "' has " + std::to_string(info.vertex_count) +
                       " vertices; the bank indexes scan vertices with uint32 (at most 4294967294)");
  check_finite(header.base_vertices, "base model of subject '" + info.id + "'");
  check_indices(header.base_faces, header.base_vertices.size(), "base model of subject '" + info.id + "'");
  if (const std::string problem = landmark_problem(header.landmarks); !problem.empty())
    throw InvalidInput("landmarks of subject '" + info.id + "': " + problem);

  auto w = std::make_unique<SubjectWriter::Impl>();
  w->bank = impl_->bank;
  w->info = info;
  w->replace = replace;
  w->object = subject_path(info.id);
  w->aside = "/staging/" + info.id + "." + std::to_string(::getpid()) + ".old";
  const Where where = b.at(w->object);
  if (!b.writing.insert(info.id).second)
    throw StoreError("subject '" + info.id + "' is already being written to " + b.name + " by this process");
  w->registered = true;
  SubjectWriter writer(std::move(w));  // from here on, a failure drops the anonymous group
  SubjectWriter::Impl& s = *writer.impl_;
  s.group = create_group(file, std::nullopt, where);
  const hid_t g = s.group.get();
  const auto at = [&](const char* name) { return b.at(s.object + "/" + name); };
  try {
    GroupHandle base = create_group(g, "base", at("base"));
    write_whole<float>(base.get(), "vertices", floats(header.base_vertices), header.base_vertices.size(), 3,
                       at("base/vertices"));
    write_whole<std::uint32_t>(base.get(), "faces", indices(header.base_faces), header.base_faces.size(), 3,
                               at("base/faces"));
    base.reset();
    if (!header.landmarks.names.empty()) write_landmarks(g, header.landmarks, at("landmarks"));
    create_group(g, "skin", at("skin"));
  create_group(g, "unmapped", at("unmapped"));
  auto buffers = std::make_shared<EncodeBuffers>();
  s.triangle = RowAppender<std::uint32_t>(
      create_dataset<std::uint32_t>(g, "skin/triangle", 0, 1, true, at("skin/triangle")), 1,
      at("skin/triangle"), buffers);
  s.uvd = RowAppender<float>(create_dataset<float>(g, "skin/uvd", 0, 3, true, at("skin/uvd")), 3, at("skin/uvd"),
                             buffers);
  s.mapped = RowAppender<std::uint8_t>(
      create_dataset<std::uint8_t>(g, "skin/mapped", 0, 1, true, at("skin/mapped")), 1, at("skin/mapped"),
      buffers);
  s.unmapped_vertex = RowAppender<std::uint32_t>(
      create_dataset<std::uint32_t>(g, "unmapped/vertex", 0, 1, true, at("unmapped/vertex")), 1,
      at("unmapped/vertex"), buffers);
  s.unmapped_position =
      RowAppender<float>(create_dataset<float>(g, "unmapped/position", 0, 3, true, at("unmapped/position")),
                         3, at("unmapped/position"), buffers);
  s.faces = RowAppender<std::uint32_t>(create_dataset<std::uint32_t>(g, "faces", 0, 3, true, at("faces")), 3,
                                       at("faces"), buffers);
  } catch (...) {
    b.seal();  // a failed write (see OpenBank::seal)
    throw;
  }
  return writer;
}

// --- SubjectReader -------------------------------------------------------------------------------

struct SubjectReader::Impl {
  std::shared_ptr<OpenBank> bank;
  std::string object;  // "/subjects/<id>"
  SubjectInfo info;
  std::vector<Vec3f> base_vertices;
  std::vector<Tri> base_faces;
  DatasetHandle triangle, uvd, mapped, unmapped_vertex, unmapped_position, faces;
  DatasetHandle correction_covered, correction_cluster;  // opened by the first read_correction_rows()
  std::uint64_t unmapped_count = 0;
  std::uint64_t domain_triangles = 0;  // triangles skin tuples may refer to, 0 when unknown
  std::uint64_t base_domain_triangles = 0;  // base faces * 4^domain_levels, 0 when unknown

  Where at(const char* name) const { return bank->at(object + "/" + name); }
  void check_range(const char* what, std::uint64_t first, std::size_t count, std::uint64_t size) const {
    if (first > size || count > size - first)
      throw StoreError(bank->name + ": " + what + " rows [" + std::to_string(first) + ", " +
                       std::to_string(first + count) + ") are outside the " + std::to_string(size) +
                       " rows of subject '" + info.id + "'");
  }
  [[noreturn]] void corrupt(const char* name, std::uint64_t row, const std::string& problem) const {
    throw StoreError(bank->name + ": " + object + "/" + name + " row " + std::to_string(row) + ": " +
                     problem + " (damaged bank)");
  }
};

SubjectReader::SubjectReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SubjectReader::~SubjectReader() = default;
SubjectReader::SubjectReader(SubjectReader&&) noexcept = default;

SubjectReader Bank::open_subject(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  auto r = std::make_unique<SubjectReader::Impl>();
  r->bank = impl_->bank;
  r->object = subject_path(id);
  const hid_t g = group.get();
  r->info = read_info(g, b.at(r->object));
  r->base_vertices = read_whole<Vec3f, float>(g, "base/vertices", 3, r->at("base/vertices"));
  r->base_faces = read_whole<Tri, std::uint32_t>(g, "base/faces", 3, r->at("base/faces"));
  for (std::size_t i = 0; i < r->base_faces.size(); ++i)
    for (std::uint32_t v : r->base_faces[i])
      if (v >= r->base_vertices.size()) r->corrupt("base/faces", i, "vertex index out of range");
  if (r->info.domain_levels <= 12)
    r->base_domain_triangles = std::uint64_t(r->base_faces.size()) << (2 * r->info.domain_levels);
  r->domain_triangles = r->base_domain_triangles;
  // A two-stage subject's skin is on the simplified model's domain (its faces * 4^levels).
  if (link_exists(g, "two_stage", r->at("two_stage"))) {
    GroupHandle two = open_group(g, "two_stage", r->at("two_stage"));
    const std::uint32_t levels = read_scalar_attribute<std::uint32_t>(two.get(), "levels", r->at("two_stage"));
    DatasetHandle faces = open_dataset(two.get(), "faces", r->at("two_stage/faces"));
    const hsize_t rows = dataset_rows<std::uint32_t>(faces.get(), 3, r->at("two_stage/faces"));
    r->domain_triangles = levels <= 3 ? std::uint64_t(rows) << (2 * levels) : 0;
  }

  const SubjectInfo& info = r->info;
  const auto expect = [&](hsize_t rows, const char* name, hsize_t expected) {
    if (rows != expected)
      throw StoreError(b.name + ": " + r->object + "/" + name + " has " + std::to_string(rows) +
                       " rows, expected " + std::to_string(expected) + " (damaged bank)");
  };
  r->triangle = open_dataset(g, "skin/triangle", r->at("skin/triangle"));
  expect(dataset_rows<std::uint32_t>(r->triangle.get(), 1, r->at("skin/triangle")), "skin/triangle",
         info.vertex_count);
  r->uvd = open_dataset(g, "skin/uvd", r->at("skin/uvd"));
  expect(dataset_rows<float>(r->uvd.get(), 3, r->at("skin/uvd")), "skin/uvd", info.vertex_count);
  r->mapped = open_dataset(g, "skin/mapped", r->at("skin/mapped"));
  expect(dataset_rows<std::uint8_t>(r->mapped.get(), 1, r->at("skin/mapped")), "skin/mapped",
         info.vertex_count);
  r->unmapped_count = info.vertex_count - info.mapped_count;
  r->unmapped_vertex = open_dataset(g, "unmapped/vertex", r->at("unmapped/vertex"));
  expect(dataset_rows<std::uint32_t>(r->unmapped_vertex.get(), 1, r->at("unmapped/vertex")),
         "unmapped/vertex", r->unmapped_count);
  r->unmapped_position = open_dataset(g, "unmapped/position", r->at("unmapped/position"));
  expect(dataset_rows<float>(r->unmapped_position.get(), 3, r->at("unmapped/position")), "unmapped/position",
         r->unmapped_count);
  r->faces = open_dataset(g, "faces", r->at("faces"));
  expect(dataset_rows<std::uint32_t>(r->faces.get(), 3, r->at("faces")), "faces", info.triangle_count);
  return SubjectReader(std::move(r));
}

const SubjectInfo& SubjectReader::info() const { return impl_->info; }
const std::vector<Vec3f>& SubjectReader::base_vertices() const { return impl_->base_vertices; }
const std::vector<Tri>& SubjectReader::base_faces() const { return impl_->base_faces; }


std::uint64_t SubjectReader::unmapped_count() const { return impl_->unmapped_count; }

void SubjectReader::read_skin(std::uint64_t first, std::span<SkinTuple> out) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  r.check_range("skin", first, out.size(), r.info.vertex_count);
  // Block by block (aligned with the chunks when the caller reads from a chunk boundary), so the
  // temporary columns stay small whatever out.size() is.
  const std::size_t block = std::min<std::size_t>(out.size(), kReadRows);
  std::vector<std::uint32_t> tri(block);
  std::vector<float> uvd(3 * block);
  std::vector<std::uint8_t> flag(block);
  for (std::size_t done = 0; done < out.size();) {
    const std::size_t n = std::min(block, out.size() - done);
    const std::uint64_t row = first + done;
    read_rows<std::uint32_t>(r.triangle.get(), row, n, 1, tri.data(), r.at("skin/triangle"));
    read_rows<float>(r.uvd.get(), row, n, 3, uvd.data(), r.at("skin/uvd"));
    read_rows<std::uint8_t>(r.mapped.get(), row, n, 1, flag.data(), r.at("skin/mapped"));
    for (std::size_t i = 0; i < n; ++i) {
      SkinTuple& t = out[done + i];
      t.triangle = tri[i];
      t.u = uvd[3 * i];
      t.v = uvd[3 * i + 1];
      t.d = uvd[3 * i + 2];
      if (flag[i] != (t.mapped() ? 1 : 0))
        r.corrupt("skin/mapped", row + i, "flag disagrees with skin/triangle");
      if (t.mapped() && r.domain_triangles > 0 && t.triangle >= r.domain_triangles)
        r.corrupt("skin/triangle", row + i, "domain triangle out of range");
    }
    done += n;
  }
}

void SubjectReader::read_unmapped(std::uint64_t first, std::span<std::uint32_t> vertex_index,
                                  std::span<Vec3f> position) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  if (vertex_index.size() != position.size())
    throw StoreError(r.bank->name + ": read_unmapped of subject '" + r.info.id + "' got " +
                     std::to_string(vertex_index.size()) + " index slots but " +
                     std::to_string(position.size()) + " position slots");
  r.check_range("unmapped", first, vertex_index.size(), r.unmapped_count);
  read_rows<std::uint32_t>(r.unmapped_vertex.get(), first, vertex_index.size(), 1, vertex_index.data(),
                           r.at("unmapped/vertex"));
  read_rows<float>(r.unmapped_position.get(), first, position.size(), 3, floats(position),
                   r.at("unmapped/position"));
  for (std::size_t i = 0; i < vertex_index.size(); ++i)
    if (vertex_index[i] >= r.info.vertex_count)
      r.corrupt("unmapped/vertex", first + i, "vertex index out of range");
}

std::optional<CorrectionRecord> SubjectReader::read_correction(CorrectionRows rows) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  const OpenBank& b = *r.bank;
  const std::string object = r.object + "/correction";
  if (!link_exists(b.file.get(), object, b.at(object))) return std::nullopt;
  GroupHandle subject = open_group(b.file.get(), r.object, b.at(r.object));
  CorrectionRecord c = read_correction_group(subject.get(), object, b, rows, r.unmapped_count);
  if (const std::string problem = correction_problem(c, r.info.vertex_count, r.unmapped_count, r.domain_triangles,
                                                     rows == CorrectionRows::Deferred);
      !problem.empty())
    throw StoreError(b.name + ": " + object + ": " + problem + " (damaged bank)");
  return c;
}

void SubjectReader::read_correction_rows(std::uint64_t first, std::span<std::uint8_t> covered,
                                         std::span<std::uint32_t> cluster, std::uint64_t clusters) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  const OpenBank& b = *r.bank;
  const std::string object = r.object + "/correction";
  if (covered.size() != cluster.size())
    throw StoreError(b.name + ": " + object + ": read_correction_rows with spans of different sizes");
  if (first > r.unmapped_count || covered.size() > r.unmapped_count - first)
    throw StoreError(b.name + ": " + object + ": rows [" + std::to_string(first) + ", " +
                     std::to_string(first + covered.size()) + ") are outside its " + std::to_string(r.unmapped_count) +
                     " unmapped rows");
  if (covered.empty()) return;
  if (!r.correction_covered) {
    GroupHandle g = open_group(b.file.get(), object, b.at(object));
    r.correction_covered = open_dataset(g.get(), "unmapped_covered", r.at("correction/unmapped_covered"));
    r.correction_cluster = open_dataset(g.get(), "unmapped_cluster", r.at("correction/unmapped_cluster"));
  }
  read_rows<std::uint8_t>(r.correction_covered.get(), first, covered.size(), 1, covered.data(),
                          r.at("correction/unmapped_covered"));
  read_rows<std::uint32_t>(r.correction_cluster.get(), first, cluster.size(), 1, cluster.data(),
                           r.at("correction/unmapped_cluster"));
  for (std::size_t i = 0; i < covered.size(); ++i)
    if (const std::string p = unmapped_row_problem(covered[i], cluster[i], clusters, first + i); !p.empty())
      throw StoreError(b.name + ": " + object + ": " + p + " (damaged bank)");
}

std::optional<TwoStageRecord> SubjectReader::read_two_stage() {
  silence_hdf5_errors();
  Impl& r = *impl_;
  const OpenBank& b = *r.bank;
  const std::string object = r.object + "/two_stage";
  if (!link_exists(b.file.get(), object, b.at(object))) return std::nullopt;
  GroupHandle g = open_group(b.file.get(), object, b.at(object));
  const hid_t h = g.get();
  const auto at = [&](const char* name) { return b.at(object + "/" + name); };
  TwoStageRecord t;
  t.levels = read_scalar_attribute<std::uint32_t>(h, "levels", b.at(object));
  t.simplified.vertices = read_whole<Vec3f, float>(h, "vertices", 3, at("vertices"));
  t.simplified.faces = read_whole<Tri, std::uint32_t>(h, "faces", 3, at("faces"));
  const std::vector<std::uint32_t> tri = read_whole<std::uint32_t, std::uint32_t>(h, "triangle", 1, at("triangle"));
  const std::vector<Vec3f> uvd = read_whole<Vec3f, float>(h, "uvd", 3, at("uvd"));
  if (tri.size() != uvd.size())
    throw StoreError(b.name + ": " + object + ": triangle and uvd differ in length (damaged bank)");
  t.tuples.resize(tri.size());
  for (std::size_t i = 0; i < tri.size(); ++i) t.tuples[i] = {tri[i], uvd[i].x, uvd[i].y, uvd[i].z};
  t.correction = read_correction_group(h, object + "/correction", b);
  if (const std::string problem = two_stage_problem(t, r.base_domain_triangles); !problem.empty())
    throw StoreError(b.name + ": " + object + ": " + problem + " (damaged bank)");
  return t;
}

void SubjectReader::read_faces(std::uint64_t first, std::span<Tri> out) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  r.check_range("faces", first, out.size(), r.info.triangle_count);
  read_rows<std::uint32_t>(r.faces.get(), first, out.size(), 3, indices(out), r.at("faces"));
  for (std::size_t i = 0; i < out.size(); ++i)
    for (std::uint32_t v : out[i])
      if (v >= r.info.vertex_count) r.corrupt("faces", first + i, "vertex index out of range");
}

}  // namespace skinbank::store

#pragma once
// Internal to skinbank_store (not installed): rows of the bank's datasets read and written, whole or
// in ranges, and the chunked appender the subject writer streams through (one encoded chunk per
// write, chunk_codec.h); reads of the bank's own chunks decode them in parallel with libdeflate.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <cstring>

#include "store/detail/bank_internal.h"
#include "store/detail/chunk_codec.h"

namespace skinbank::store::detail {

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
  if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED || H5Pget_chunk(dcpl.get(), 2, chunk) != rank ||
      chunk[0] == 0 || first % chunk[0] != 0 || (rank == 2 && chunk[1] != hsize_t(cols)) ||
      H5Pget_nfilters(dcpl.get()) != 3)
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
    status[c] = detail::decode_chunk(stored[c].bytes.data(), stored[c].bytes.size(), sizeof(T), target,
                                     raw_bytes, scratch);
    if (status[c] == detail::DecodeStatus::Ok && n < chunk_rows)
      std::memcpy(out, raw.data(), n * row_elements * sizeof(T));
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

//! Rows per chunk of a chunked dataset; 0 for any other layout.
inline hsize_t chunk_rows_of(hid_t dataset) {
  const hid_t dcpl = H5Dget_create_plist(dataset);
  if (dcpl < 0) {
    H5Eclear2(H5E_DEFAULT);
    return 0;
  }
  hsize_t chunk[2] = {0, 0};
  const bool chunked = H5Pget_layout(dcpl) == H5D_CHUNKED && H5Pget_chunk(dcpl, 2, chunk) > 0;
  H5Pclose(dcpl);
  return chunked ? chunk[0] : 0;
}

//! Reads rows [first, first + rows) into data; the caller checked the range.
template <class T>
void read_rows(hid_t dataset, hsize_t first, hsize_t rows, int cols, T* data, const Where& where) {
  if (rows == 0) return;
  if (read_rows_direct<T>(dataset, first, rows, cols, data, where)) return;
  // A range that starts inside a chunk (the unmapped rows of a block of vertices): the chunks it
  // covers are decoded whole, as above, and its rows copied out, rather than inflated by HDF5.
  if (const hsize_t chunk_rows = chunk_rows_of(dataset); chunk_rows > 0 && first % chunk_rows != 0) {
    const hsize_t start = first - first % chunk_rows, covered = first - start + rows;
    std::vector<T> covering(std::size_t(covered) * std::size_t(cols));
    if (read_rows_direct<T>(dataset, start, covered, cols, covering.data(), where)) {
      std::memcpy(data, covering.data() + std::size_t(first - start) * std::size_t(cols),
                  std::size_t(rows) * std::size_t(cols) * sizeof(T));
      return;
    }
  }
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

//! Reads of successive ranges of one chunked dataset (the unmapped rows of one block of vertices
//! after another) that start and end inside chunks: the chunk a read ends inside is kept decoded, so
//! that the next read takes its first rows from it and every chunk is decoded once. Ranges that do not
//! go on from the last are read as read_rows reads them.
template <class T>
class SequentialRows {
 public:
  //! Reads rows [first, first + rows) of `dataset`, which has total_rows rows and cols per row, into
  //! data; the caller checked the range.
  void read(hid_t dataset, hsize_t total_rows, hsize_t first, hsize_t rows, int cols, T* data,
            const Where& where) {
    if (rows == 0) return;
    const std::size_t row_elements = std::size_t(cols);
    if (first >= held_first_ && first < held_first_ + held_rows_) {
      const hsize_t n = std::min(rows, held_first_ + held_rows_ - first);
      std::memcpy(data, held_.data() + std::size_t(first - held_first_) * row_elements,
                  std::size_t(n) * row_elements * sizeof(T));
      first += n;
      rows -= n;
      data += std::size_t(n) * row_elements;
      if (rows == 0) return;
    }
    if (chunk_rows_ == 0) chunk_rows_ = chunk_rows_of(dataset);
    if (chunk_rows_ == 0 || first % chunk_rows_ != 0) {
      read_rows<T>(dataset, first, rows, cols, data, where);
      return;
    }
    const hsize_t whole = rows / chunk_rows_ * chunk_rows_;
    read_rows<T>(dataset, first, whole, cols, data, where);
    first += whole;
    rows -= whole;
    data += std::size_t(whole) * row_elements;
    if (rows == 0) return;
    // The chunk the range ends inside, whole (or up to the end of the dataset), for the next read.
    const hsize_t n = std::min(chunk_rows_, total_rows - first);
    held_.resize(std::size_t(n) * row_elements);
    held_rows_ = 0;
    read_rows<T>(dataset, first, n, cols, held_.data(), where);
    held_first_ = first;
    held_rows_ = n;
    std::memcpy(data, held_.data(), std::size_t(rows) * row_elements * sizeof(T));
  }

 private:
  hsize_t chunk_rows_ = 0;
  hsize_t held_first_ = 0, held_rows_ = 0;
  std::vector<T> held_;
};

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
                     " rows, more than its " + std::to_string(stored) +
                     " stored bytes can hold (damaged bank)");
  std::vector<Row> out(rows);
  read_rows<T>(ds.get(), 0, rows, cols, reinterpret_cast<T*>(out.data()), where);
  return out;
}

//! A writer's chunk-encoding buffers, shared by all its RowAppenders (they write one at a time, so one
//! set of buffers serves them all instead of one per dataset).
struct EncodeBuffers {
  ChunkBuffers single;                             // padding and shuffle buffers of a one-chunk write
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

}  // namespace skinbank::store::detail

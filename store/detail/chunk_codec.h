#pragma once
// Internal to skinbank_store: the filter pipeline of the bank's chunked datasets (shuffle, deflate,
// Fletcher32, HDF5 filter ids 2, 1, 3), done here instead of inside HDF5 so the streamed chunks are
// compressed with libdeflate (several times faster than HDF5's zlib call at the same level) and
// written with H5Dwrite_chunk. The bytes are exactly what HDF5's own filters produce and expect, so
// HDF5 (h5py, h5dump) reads them back through its built-in pipeline, checksum included; the store's
// own tests read everything back through HDF5 to keep it so.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace skinbank::store::detail {

//! HDF5's Fletcher32 (H5checksum.c): 16-bit big-endian words, sums started at 0.
std::uint32_t hdf5_fletcher32(const std::uint8_t* data, std::size_t size);

//! Encodes one chunk of `size` bytes of elements of element_size bytes into out (replaced):
//! byte shuffle (skipped for 1-byte elements, as H5Z_shuffle does), zlib stream at `level`, then
//! the Fletcher32 of the compressed bytes appended little-endian.
void encode_chunk(const void* data, std::size_t size, std::size_t element_size, int level,
                  std::vector<std::uint8_t>& out, std::vector<std::uint8_t>& scratch);

enum class DecodeStatus { Ok, Checksum, Corrupt };

//! Decodes one stored chunk (as encode_chunk or HDF5's own pipeline made it) of `size` raw bytes of
//! elements of element_size bytes into out: Fletcher32 checked first (HDF5's rule: the sum stored
//! little-endian, or byte-reversed as old HDF5 versions wrote it), then zlib inflated with libdeflate
//! to exactly `size` bytes, then unshuffled. Checksum: the sum does not match; Corrupt: the stream does
//! not inflate to `size` bytes.
DecodeStatus decode_chunk(const std::uint8_t* stored, std::size_t stored_size, std::size_t element_size,
                          void* out, std::size_t size, std::vector<std::uint8_t>& scratch);

}  // namespace skinbank::store::detail

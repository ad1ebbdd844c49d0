#include "store/detail/chunk_codec.h"

#include <libdeflate.h>

#include <bit>
#include <cstring>
#include <memory>
#include <new>

namespace skinbank::store::detail {

std::uint32_t hdf5_fletcher32(const std::uint8_t* data, std::size_t size) {
  std::size_t words = size / 2;
  std::uint32_t sum1 = 0, sum2 = 0;
  // 360 is the most 16-bit words that can be summed before the 32-bit sums could overflow.
  while (words) {
    std::size_t block = words > 360 ? 360 : words;
    words -= block;
    do {
      sum1 += (std::uint32_t(data[0]) << 8) | std::uint32_t(data[1]);
      data += 2;
      sum2 += sum1;
    } while (--block);
    sum1 = (sum1 & 0xffff) + (sum1 >> 16);
    sum2 = (sum2 & 0xffff) + (sum2 >> 16);
  }
  if (size % 2) {
    sum1 += std::uint32_t(*data) << 8;
    sum2 += sum1;
    sum1 = (sum1 & 0xffff) + (sum1 >> 16);
    sum2 = (sum2 & 0xffff) + (sum2 >> 16);
  }
  sum1 = (sum1 & 0xffff) + (sum1 >> 16);
  sum2 = (sum2 & 0xffff) + (sum2 >> 16);
  return (sum2 << 16) | sum1;
}

namespace {

struct CompressorDeleter {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

libdeflate_compressor* compressor(int level) {
  thread_local std::unique_ptr<libdeflate_compressor, CompressorDeleter> cached[13];
  if (!cached[level]) cached[level].reset(libdeflate_alloc_compressor(level));
  if (!cached[level]) throw std::bad_alloc();
  return cached[level].get();
}

}  // namespace

void encode_chunk(const void* data, std::size_t size, std::size_t element_size, int level,
                  std::vector<std::uint8_t>& out, std::vector<std::uint8_t>& scratch) {
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  const std::uint8_t* input = bytes;
  if (element_size > 1) {
    // H5Z_filter_shuffle: byte j of element i goes to j * n + i; trailing bytes of a partial element
    // (never present here: chunks hold whole elements) would be copied unchanged.
    const std::size_t n = size / element_size;
    scratch.resize(size);
    for (std::size_t j = 0; j < element_size; ++j) {
      std::uint8_t* dst = scratch.data() + j * n;
      const std::uint8_t* src = bytes + j;
      for (std::size_t i = 0; i < n; ++i) dst[i] = src[i * element_size];
    }
    std::memcpy(scratch.data() + n * element_size, bytes + n * element_size, size - n * element_size);
    input = scratch.data();
  }
  libdeflate_compressor* c = compressor(level);
  const std::size_t bound = libdeflate_zlib_compress_bound(c, size);
  out.resize(bound + 4);
  const std::size_t compressed = libdeflate_zlib_compress(c, input, size, out.data(), bound);
  if (compressed == 0) throw std::bad_alloc();  // cannot happen with the bound; keep it loud
  const std::uint32_t sum = hdf5_fletcher32(out.data(), compressed);
  out.resize(compressed + 4);
  for (int k = 0; k < 4; ++k) out[compressed + std::size_t(k)] = std::uint8_t(sum >> (8 * k));
}

namespace {

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

// The inverse of encode_chunk's shuffle: byte j of element i comes from j * n + i. For elements of
// whole 32-bit words, each word is put together from four byte rows and stored at once, rather than
// written a byte at a time with a stride.
template <std::size_t E>
void unshuffle(const std::uint8_t* src, std::size_t n, std::uint8_t* dst) {
  static_assert(E % 4 == 0);
  static_assert(std::endian::native == std::endian::little, "the words below are put together little-endian");
  for (std::size_t w = 0; w < E; w += 4) {
    const std::uint8_t *b0 = src + w * n, *b1 = b0 + n, *b2 = b1 + n, *b3 = b2 + n;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t word = std::uint32_t(b0[i]) | std::uint32_t(b1[i]) << 8 |
                                 std::uint32_t(b2[i]) << 16 | std::uint32_t(b3[i]) << 24;
      std::memcpy(dst + i * E + w, &word, 4);
    }
  }
}

void unshuffle_any(const std::uint8_t* src, std::size_t n, std::size_t element_size, std::uint8_t* dst) {
  for (std::size_t j = 0; j < element_size; ++j)
    for (std::size_t i = 0; i < n; ++i) dst[i * element_size + j] = src[j * n + i];
}

libdeflate_decompressor* decompressor() {
  thread_local std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> cached;
  if (!cached) cached.reset(libdeflate_alloc_decompressor());
  if (!cached) throw std::bad_alloc();
  return cached.get();
}

}  // namespace

DecodeStatus decode_chunk(const std::uint8_t* stored, std::size_t stored_size, std::size_t element_size,
                          void* out, std::size_t size, std::vector<std::uint8_t>& scratch) {
  if (stored_size < 4) return DecodeStatus::Checksum;
  const std::size_t body = stored_size - 4;
  const std::uint32_t sum = hdf5_fletcher32(stored, body);
  std::uint32_t kept = 0;
  for (int k = 0; k < 4; ++k) kept |= std::uint32_t(stored[body + std::size_t(k)]) << (8 * k);
  const std::uint32_t reversed =
      ((sum & 0xff) << 24) | ((sum & 0xff00) << 8) | ((sum >> 8) & 0xff00) | (sum >> 24);
  if (kept != sum && kept != reversed) return DecodeStatus::Checksum;
  auto* bytes = static_cast<std::uint8_t*>(out);
  std::uint8_t* target = bytes;
  if (element_size > 1) {
    scratch.resize(size);
    target = scratch.data();
  }
  std::size_t actual = 0;
  if (libdeflate_zlib_decompress(decompressor(), stored, body, target, size, &actual) != LIBDEFLATE_SUCCESS ||
      actual != size)
    return DecodeStatus::Corrupt;
  if (element_size > 1) {
    const std::size_t n = size / element_size;
    if (element_size == 4)
      unshuffle<4>(scratch.data(), n, bytes);
    else if (element_size == 8)
      unshuffle<8>(scratch.data(), n, bytes);
    else
      unshuffle_any(scratch.data(), n, element_size, bytes);
    std::memcpy(bytes + n * element_size, scratch.data() + n * element_size, size - n * element_size);
  }
  return DecodeStatus::Ok;
}

}  // namespace skinbank::store::detail

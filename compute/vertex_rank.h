#pragma once
// Rank over a bit vector (Jacobson 1989; the block layout of "rank9"-style succinct structures,
// S. Vigna, "Broadword implementation of rank/select queries", WEA 2008, simplified): which vertices
// of a scan are kept, and the new index of a kept vertex, in about 1.1 bits per vertex. Used when
// reconstitution crops vertices and must renumber the faces without a full index map.
#include <bit>
#include <cstdint>
#include <vector>

namespace skinbank {

class VertexRank {
 public:
  //! All n vertices kept until drop() says otherwise; call finalize() before rank().
  explicit VertexRank(std::uint64_t n) : n_(n), words_((n + 63) / 64, ~std::uint64_t(0)) {
    if (n % 64) words_.back() = (std::uint64_t(1) << (n % 64)) - 1;
  }
  void drop(std::uint64_t i) { words_[i / 64] &= ~(std::uint64_t(1) << (i % 64)); }
  bool kept(std::uint64_t i) const { return (words_[i / 64] >> (i % 64)) & 1; }
  //! Builds the block counts: one uint64 per 8 words (512 vertices).
  void finalize() {
    blocks_.assign(words_.size() / 8 + 1, 0);
    std::uint64_t sum = 0;
    for (std::size_t w = 0; w < words_.size(); ++w) {
      if (w % 8 == 0) blocks_[w / 8] = sum;
      sum += std::uint64_t(std::popcount(words_[w]));
    }
    if (words_.size() % 8 == 0) blocks_[words_.size() / 8] = sum;
    kept_ = sum;
  }
  //! Kept vertices before i (= the new index of i when i is kept). \pre finalize() was called.
  std::uint64_t rank(std::uint64_t i) const {
    const std::size_t w = std::size_t(i / 64);
    std::uint64_t r = blocks_[w / 8];
    for (std::size_t k = w & ~std::size_t(7); k < w; ++k) r += std::uint64_t(std::popcount(words_[k]));
    return r + std::uint64_t(std::popcount(words_[w] & ((std::uint64_t(1) << (i % 64)) - 1)));
  }
  std::uint64_t kept_count() const { return kept_; }
  std::uint64_t size() const { return n_; }

 private:
  std::uint64_t n_;
  std::vector<std::uint64_t> words_;
  std::vector<std::uint64_t> blocks_;
  std::uint64_t kept_ = 0;
};

}  // namespace skinbank

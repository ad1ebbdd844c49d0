#include "compute/landmarks/detail/shape_model.h"

#include <dlib/float_details.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

namespace skinbank::landmarks::detail {
namespace {

// dlib's serialization (dlib/serialize.h), as dlib::shape_predictor writes it:
// - an integer is a control byte, whose low four bits count the bytes that follow (1 to the type's
//   size; 0x80 is the sign of a signed type, and the bits 0x70 are ignored), then its magnitude in
//   that many bytes, least significant first;
// - a float is its mantissa (int64) and exponent (int16) as integers, worth mantissa * 2^exponent
//   (dlib::float_details, whose exponents 32000-32002 stand for infinities and NaN); a control byte
//   with any of the bits 0x70 set starts dlib's old text format instead, which is not read here;
// - a std::vector is its size (unsigned long), then its elements; a dlib::matrix its rows and columns
//   (long, negated by the current format), then its elements row by row; a dlib::vector<float, 2> its
//   x and y.

// dlib's conversion (dlib::float_details) is std::ldexp(float(mantissa), exponent). A float's mantissa
// as dlib writes it has at most 24 bits, so float(mantissa) is exact, and mantissa * 2^exponent is
// exact in double: rounding that to float is the one rounding ldexp makes, at a fraction of its cost.
// Anything else takes dlib's conversion.
float to_float(std::int64_t mantissa, std::int16_t exponent) {
  if (mantissa > -(std::int64_t(1) << 24) && mantissa < (std::int64_t(1) << 24) && exponent > -1000 &&
      exponent < 1000)
    return float(double(mantissa) * std::bit_cast<double>(std::uint64_t(exponent + 1023) << 52));
  return float(dlib::float_details(mantissa, exponent));
}

class Reader {
 public:
  explicit Reader(std::istream& in) : in_(in), buf_(std::size_t(1) << 20) {}

  std::uint64_t offset() const { return consumed_ + pos_; }

  [[noreturn]] void fail(std::uint64_t byte, std::string problem) const {
    throw ShapeModelError{byte, std::move(problem)};
  }

  template <class T>
  T integer(const char* what) {
    static_assert(std::is_integral_v<T> && sizeof(T) <= 8);
    const std::uint64_t at = offset();
    if (end_ - pos_ < 9) refill();
    if (pos_ == end_) fail(at, "the file ends before the model does");
    const unsigned char control = buf_[pos_];
    const unsigned size = std::is_signed_v<T> ? (control & 0x0Fu) : (control & 0x8Fu);
    if (size == 0 || size > sizeof(T))
      fail(at, std::string("not a dlib shape model: a ") + what + " takes " +
                   std::to_string(control & 0x0Fu) + " bytes where 1 to " + std::to_string(sizeof(T)) +
                   " fit");
    if (end_ - pos_ < 1 + size) fail(at, "the file ends before the model does");
    // Least significant byte first: the eight bytes after the control byte, masked to `size` (after a
    // refill the buffer holds at least 9 bytes unless the file ends sooner).
    std::uint64_t magnitude = 0;
    if (std::endian::native == std::endian::little && end_ - pos_ >= 9) {
      std::memcpy(&magnitude, buf_.data() + pos_ + 1, 8);
      if (size < 8) magnitude &= (std::uint64_t(1) << (8 * size)) - 1;
    } else {
      for (unsigned i = size; i-- > 0;) magnitude = (magnitude << 8) | buf_[pos_ + 1 + i];
    }
    pos_ += 1 + size;
    if constexpr (std::is_signed_v<T>) {
      // Written from a T, a magnitude fits T (the least value aside, which dlib cannot write either).
      if (magnitude > std::uint64_t(std::numeric_limits<T>::max()))
        fail(at, std::string("not a dlib shape model: a ") + what + " out of range");
      const T value = T(magnitude);
      return (control & 0x80u) ? T(-value) : value;
    } else {
      return T(magnitude);
    }
  }

  float real(const char* what) {
    if (peek() & 0x70u)
      fail(offset(), std::string("not a dlib shape model in dlib's binary format (") + what +
                         " in dlib's old text format, or not dlib's at all)");
    const auto mantissa = integer<std::int64_t>(what);
    const auto exponent = integer<std::int16_t>(what);
    return to_float(mantissa, exponent);
  }

  //! `n` floats, as real() reads them one by one: the model is almost all floats (16 million of
  //! them), so those the buffer holds are decoded from a local pointer, and anything out of the
  //! ordinary (the buffer's end, an unusual control byte) is left to real(), which reads it or
  //! reports it.
  void reals(float* out, std::size_t n, const char* what) {
    // A float takes at most 12 bytes (two control bytes, 8 + 2 bytes of magnitude); reading it loads
    // up to 18 from its start (8 bytes after each control byte).
    constexpr std::size_t kMost = 12, kReach = 18;
    while (n > 0) {
      if (end_ - pos_ < kReach) refill();
      const std::size_t held = end_ - pos_;
      std::size_t fast = std::endian::native == std::endian::little && held >= kReach
                             ? std::min(n, (held - kReach) / kMost + 1)
                             : 0;
      const unsigned char* p = buf_.data() + pos_;
      for (; fast > 0; --fast, --n) {
        const unsigned m = p[0];
        const unsigned m_size = m & 0x0Fu;
        if ((m & 0x70u) || m_size == 0 || m_size > 8) break;
        std::uint64_t m_bits;
        std::memcpy(&m_bits, p + 1, 8);
        if (m_size < 8) m_bits &= (std::uint64_t(1) << (8 * m_size)) - 1;
        const unsigned char* q = p + 1 + m_size;
        const unsigned e = q[0];
        const unsigned e_size = e & 0x0Fu;
        if (e_size == 0 || e_size > 2 || m_bits > std::uint64_t(std::numeric_limits<std::int64_t>::max()))
          break;
        std::uint64_t e_bits;
        std::memcpy(&e_bits, q + 1, 8);
        e_bits &= e_size == 1 ? 0xFFu : 0xFFFFu;
        if (e_bits > 0x7FFFu) break;
        const auto mantissa = (m & 0x80u) ? -std::int64_t(m_bits) : std::int64_t(m_bits);
        const auto exponent = std::int16_t((e & 0x80u) ? -std::int16_t(e_bits) : std::int16_t(e_bits));
        *out++ = to_float(mantissa, exponent);
        p = q + 1 + e_size;
      }
      pos_ = std::size_t(p - buf_.data());
      if (n > 0 && (fast > 0 || held < kReach)) {  // stopped at something unusual, or near the end
        *out++ = real(what);
        --n;
      }
    }
  }

  bool at_end() {
    if (pos_ < end_) return false;
    refill();
    return pos_ == end_;
  }

 private:
  int peek() {
    if (pos_ == end_) refill();
    if (pos_ == end_) fail(offset(), "the file ends before the model does");
    return buf_[pos_];
  }

  // Keeps the bytes not yet taken and reads after them.
  void refill() {
    const std::size_t kept = end_ - pos_;
    std::memmove(buf_.data(), buf_.data() + pos_, kept);
    consumed_ += pos_;
    pos_ = 0;
    end_ = kept;
    if (!in_) return;
    in_.read(reinterpret_cast<char*>(buf_.data() + kept), std::streamsize(buf_.size() - kept));
    end_ += std::size_t(in_.gcount());
    if (in_.bad())
      fail(consumed_ + end_, "the file cannot be read (a read failed: a directory, or an I/O error)");
  }

  std::istream& in_;
  std::vector<unsigned char> buf_;
  std::size_t pos_ = 0, end_ = 0;
  std::uint64_t consumed_ = 0;
};

// Elements are appended as they are read (reserving at most a few thousand ahead), so that a damaged
// count runs into the end of the file instead of allocating what it claims.
template <class T, class ReadOne>
std::vector<T> read_vector(Reader& r, const char* what, ReadOne&& read_one) {
  const auto n = std::size_t(r.integer<unsigned long>(what));
  std::vector<T> out;
  out.reserve(std::min<std::size_t>(n, 4096));
  for (std::size_t i = 0; i < n; ++i) out.push_back(read_one());
  return out;
}

// A column of at most a million rows (a shape model's are two per point, 136 for iBUG's 68 points):
// a damaged size is refused before anything of that size is allocated.
dlib::matrix<float, 0, 1> read_column(Reader& r, const char* what) {
  constexpr long kMostRows = 1L << 20;
  const std::uint64_t at = r.offset();
  long rows = r.integer<long>(what), cols = r.integer<long>(what);
  if (rows < 0 || cols < 0) {  // the current format negates both (dlib flips both when either is)
    rows = -rows;
    cols = -cols;
  }
  if (cols != 1 || rows < 0 || rows > kMostRows)
    r.fail(at, std::string("not a dlib shape model: ") + what + " is a " + std::to_string(rows) + " x " +
                   std::to_string(cols) + " matrix, not a column of at most " + std::to_string(kMostRows) +
                   " rows");
  dlib::matrix<float, 0, 1> m(rows);
  if (rows > 0) r.reals(&m(0), std::size_t(rows), what);
  return m;
}

}  // namespace

ShapeModel read_shape_model(std::istream& in) {
  Reader r(in);
  ShapeModel model;
  if (const int version = r.integer<int>("version"); version != 1)
    r.fail(0, "not a dlib shape model of the version dlib writes (version " + std::to_string(version) +
                  ", not 1)");
  model.initial_shape = read_column(r, "the initial shape");
  const std::size_t coordinates = std::size_t(model.initial_shape.size());
  if (coordinates == 0 || coordinates % 2 != 0)
    r.fail(r.offset(), "not a dlib shape model: its initial shape has " + std::to_string(coordinates) +
                           " coordinates, not two per point");

  // A split's pixels are checked against its cascade's pixels once those are read (after every
  // forest): the largest pixel index each cascade's splits compare, and where its forest starts.
  struct PixelUse {
    std::uint64_t byte;
    unsigned long largest = 0;
    bool any = false;
  };
  std::vector<PixelUse> pixel_use;
  model.forests = read_vector<std::vector<dlib::impl::regression_tree>>(r, "the cascade count", [&] {
    PixelUse& use = pixel_use.emplace_back(PixelUse{r.offset()});
    return read_vector<dlib::impl::regression_tree>(r, "a forest's tree count", [&] {
      const std::uint64_t at = r.offset();
      dlib::impl::regression_tree tree;
      tree.splits = read_vector<dlib::impl::split_feature>(r, "a tree's split count", [&] {
        dlib::impl::split_feature s;
        s.idx1 = r.integer<unsigned long>("a split's pixel");
        s.idx2 = r.integer<unsigned long>("a split's pixel");
        s.thresh = r.real("a split's threshold");
        use.largest = std::max({use.largest, s.idx1, s.idx2});
        use.any = true;
        return s;
      });
      tree.leaf_values = read_vector<dlib::matrix<float, 0, 1>>(r, "a tree's leaf count",
                                                                [&] { return read_column(r, "a leaf"); });
      // dlib walks a tree's splits as a full binary tree: a leaf per split and one more, a power of
      // two of them, each a move of every coordinate.
      const std::size_t leaves = tree.leaf_values.size();
      if (leaves != tree.splits.size() + 1 || !std::has_single_bit(leaves))
        r.fail(at, "not a dlib shape model: a tree of " + std::to_string(tree.splits.size()) +
                       " splits has " + std::to_string(leaves) + " leaves");
      for (const auto& leaf : tree.leaf_values)
        if (std::size_t(leaf.size()) != coordinates)
          r.fail(at, "not a dlib shape model: a leaf moves " + std::to_string(leaf.size()) +
                         " coordinates of the " + std::to_string(coordinates));
      return tree;
    });
  });
  const std::size_t cascades = model.forests.size();
  const std::uint64_t anchors_at = r.offset();
  model.anchor_idx = read_vector<std::vector<unsigned long>>(r, "the cascade count", [&] {
    return read_vector<unsigned long>(r, "a cascade's pixel count",
                                      [&] { return r.integer<unsigned long>("a pixel's anchor"); });
  });
  const std::uint64_t deltas_at = r.offset();
  model.deltas = read_vector<std::vector<dlib::vector<float, 2>>>(r, "the cascade count", [&] {
    return read_vector<dlib::vector<float, 2>>(r, "a cascade's pixel count", [&] {
      dlib::vector<float, 2> d;
      d.x() = r.real("a pixel's offset");
      d.y() = r.real("a pixel's offset");
      return d;
    });
  });
  if (!r.at_end()) r.fail(r.offset(), "the file goes on after the shape model");

  if (model.anchor_idx.size() != cascades || model.deltas.size() != cascades)
    r.fail(anchors_at, "not a dlib shape model: " + std::to_string(cascades) + " cascades of trees but " +
                           std::to_string(model.anchor_idx.size()) + " of pixel anchors and " +
                           std::to_string(model.deltas.size()) + " of pixel offsets");
  for (std::size_t c = 0; c < cascades; ++c) {
    if (model.anchor_idx[c].size() != model.deltas[c].size())
      r.fail(deltas_at, "not a dlib shape model: cascade " + std::to_string(c) + " has " +
                            std::to_string(model.anchor_idx[c].size()) + " pixel anchors but " +
                            std::to_string(model.deltas[c].size()) + " pixel offsets");
    for (const unsigned long a : model.anchor_idx[c])
      if (a >= model.num_parts())
        r.fail(anchors_at, "not a dlib shape model: a pixel anchored to point " + std::to_string(a) + " of " +
                               std::to_string(model.num_parts()));
  }
  for (std::size_t c = 0; c < cascades; ++c)
    if (pixel_use[c].any && pixel_use[c].largest >= model.deltas[c].size())
      r.fail(pixel_use[c].byte, "not a dlib shape model: a split of cascade " + std::to_string(c) +
                                    " compares pixel " + std::to_string(pixel_use[c].largest) + " of its " +
                                    std::to_string(model.deltas[c].size()));
  return model;
}

}  // namespace skinbank::landmarks::detail

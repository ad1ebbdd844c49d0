// STL reader, binary and ascii. Binary when 80 + 4 + 50 * n == file size (n from bytes 80..83), else
// ascii when the file starts with "solid", else an error; a binary file whose header happens to start
// with "solid" is still recognised by its size. STL stores three positions per facet and no sharing,
// so vertices are welded on read: exact position match (with -0 == +0), numbered in order of first
// occurrence. Welding needs the distinct positions and a hash map from position to index, built by a
// pass in open(); that is O(distinct vertices) memory (about 30 bytes each), never the facets. The
// face pass re-reads the facets and looks their corners up.
#include <algorithm>
#include <cfloat>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "stream/detail/byte_source.h"
#include "stream/detail/readers.h"

namespace skinbank::stream::detail {
namespace {

struct PositionKey {
  std::uint32_t x, y, z;
  bool operator==(const PositionKey&) const = default;
};
struct PositionHash {
  std::size_t operator()(const PositionKey& k) const {
    std::uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
    h ^= (h >> 29) ^ (k.y * 0xBF58476D1CE4E5B9ull);
    h ^= (h >> 31) ^ (k.z * 0x94D049BB133111EBull);
    return static_cast<std::size_t>(h ^ (h >> 32));
  }
};
PositionKey key_of(Vec3f p) {
  p.x += 0.f, p.y += 0.f, p.z += 0.f;  // -0 + 0 == +0: the same point welds
  PositionKey k;
  std::memcpy(&k.x, &p.x, 4);
  std::memcpy(&k.y, &p.y, 4);
  std::memcpy(&k.z, &p.z, 4);
  return k;
}

constexpr std::uint64_t kBinaryHeader = 84;
constexpr std::uint64_t kBinaryFacet = 50;

class StlReader final : public MeshReader {
 public:
  StlReader(const std::filesystem::path& path, const ReaderOptions& options)
      : src_(std::make_unique<ByteSource>(path)) {
    info_.path = path;
    info_.format = MeshFormat::Stl;
    info_.file_size = src_->size();
    ByteSource& s = *src_;
    if (const std::byte* h = s.peek(kBinaryHeader)) {
      std::uint32_t n;
      std::memcpy(&n, h + 80, 4);  // little-endian host assumed (x86-64, aarch64)
      binary_ = kBinaryHeader + kBinaryFacet * n == s.size();
      if (binary_) info_.face_records = n;
      if (binary_ && n > options.max_elements)
        throw FormatError(
            s.file(), FormatError::Unit::Byte, 80,
            std::to_string(n) + " facets exceed the limit of " + std::to_string(options.max_elements));
    }
    if (!binary_) {
      const std::byte* h = s.peek(5);
      if (!h || std::memcmp(h, "solid", 5) != 0)
        throw FormatError(
            s.file(), FormatError::Unit::Byte, 0,
            "neither binary STL (size does not match the facet count) nor ascii STL (no 'solid')");
    }
    // The welding pass.
    Vec3f corners[3];
    start_pass();
    while (next_facet(corners)) {
      if (facets_read_ > options.max_elements)
        throw FormatError(s.file(), "more facets than the limit of " + std::to_string(options.max_elements));
      for (const Vec3f& c : corners) {
        if (index_.try_emplace(key_of(c), static_cast<std::uint32_t>(positions_.size())).second) {
          positions_.push_back(c);
          if (positions_.size() > std::numeric_limits<std::uint32_t>::max())
            throw FormatError(s.file(), "more than 2^32 distinct vertices");
        }
      }
    }
    if (!binary_) info_.face_records = facets_read_;
    info_.vertex_count = positions_.size();
  }

  std::size_t read_vertices(std::span<Vec3f> out) override {
    const std::size_t n = std::min<std::size_t>(out.size(), positions_.size() - v_read_);
    std::copy_n(positions_.begin() + static_cast<std::ptrdiff_t>(v_read_), n, out.begin());
    v_read_ += n;
    return n;
  }
  void rewind_vertices() override { v_read_ = 0; }

  std::size_t read_triangles(std::vector<Tri>& out, std::size_t max_triangles) override {
    if (!f_started_) {
      start_pass();
      f_started_ = true;
    }
    std::size_t appended = 0;
    Vec3f corners[3];
    while (appended < max_triangles && next_facet(corners)) {
      Tri t;
      for (int k = 0; k < 3; ++k) {
        const auto it = index_.find(key_of(corners[k]));
        if (it == index_.end()) throw FormatError(src_->file(), "file changed while reading");
        t[k] = it->second;
      }
      out.push_back(t);
      ++appended;
    }
    return appended;
  }
  void rewind_triangles() override { f_started_ = false; }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    if (binary_) throw FormatError(src_->file(), FormatError::Unit::Byte, src_->tell(), problem);
    throw FormatError(src_->file(), FormatError::Unit::Line, src_->line(), problem);
  }

  void start_pass() {
    ByteSource& s = *src_;
    facets_read_ = 0;
    ascii_done_ = false;
    if (binary_) {
      s.seek(kBinaryHeader);
      return;
    }
    s.seek(0, 1);
    std::string_view line;
    s.read_line(line);  // "solid [name]"; the name may hold any characters
  }

  Vec3f checked(double x, double y, double z) const {
    if (!(std::fabs(x) <= double(FLT_MAX) && std::fabs(y) <= double(FLT_MAX) &&
          std::fabs(z) <= double(FLT_MAX)))
      fail("non-finite or out-of-range vertex coordinate");
    return {float(x), float(y), float(z)};
  }

  //! The next facet's corners; false after the last one.
  bool next_facet(Vec3f (&c)[3]) { return binary_ ? next_binary(c) : next_ascii(c); }

  bool next_binary(Vec3f (&c)[3]) {
    if (facets_read_ == info_.face_records) return false;
    const std::byte* p = src_->peek(kBinaryFacet);
    if (!p) fail("file ends inside a facet");  // only if the file changed since open()
    for (int k = 0; k < 3; ++k) {
      float v[3];
      std::memcpy(v, p + 12 + 12 * k, 12);
      c[k] = {v[0], v[1], v[2]};
      if (!is_finite(c[k])) fail("non-finite vertex coordinate");
    }
    src_->consume(kBinaryFacet);
    ++facets_read_;
    return true;
  }

  std::string_view word() {
    std::string_view tok;
    const auto st = src_->token(tok);
    if (st == ByteSource::LineStatus::End) fail("file ends before 'endsolid'");
    if (st == ByteSource::LineStatus::TooLong) fail("token too long");
    return tok;
  }
  void expect(std::string_view w) {
    const std::string_view got = word();
    if (got != w) fail("expected '" + std::string(w) + "', found '" + std::string(got) + "'");
  }
  double number() {
    const std::string_view w = word();
    double v;
    if (!parse_double(w, v)) fail("malformed number '" + std::string(w) + "'");
    return v;
  }

  //! facet normal nx ny nz / outer loop / vertex x y z (x3) / endloop / endfacet ... endsolid.
  //! A file without its closing 'endsolid' is truncated and rejected.
  bool next_ascii(Vec3f (&c)[3]) {
    if (ascii_done_) return false;
    std::string_view w = word();
    while (w == "endsolid") {
      // Some exporters write several solids into one file: after the name, either the file ends or
      // another "solid name" line starts.
      std::string_view rest;
      src_->read_line(rest);
      std::string_view next;
      const auto st = src_->token(next);
      if (st == ByteSource::LineStatus::End) {
        ascii_done_ = true;
        return false;
      }
      if (st != ByteSource::LineStatus::Ok || next != "solid") fail("unexpected data after 'endsolid'");
      src_->read_line(rest);
      w = word();
    }
    if (w != "facet") fail("expected 'facet' or 'endsolid', found '" + std::string(w) + "'");
    expect("normal");
    for (int k = 0; k < 3; ++k) number();  // the stored normal is ignored (recomputed from positions)
    expect("outer");
    expect("loop");
    for (int k = 0; k < 3; ++k) {
      expect("vertex");
      const double x = number(), y = number(), z = number();
      c[k] = checked(x, y, z);
    }
    expect("endloop");
    expect("endfacet");
    ++facets_read_;
    return true;
  }

  std::unique_ptr<ByteSource> src_;
  bool binary_ = false;
  bool ascii_done_ = false;
  std::uint64_t facets_read_ = 0;
  std::vector<Vec3f> positions_;
  std::unordered_map<PositionKey, std::uint32_t, PositionHash> index_;
  std::size_t v_read_ = 0;
  bool f_started_ = false;
};

}  // namespace

std::unique_ptr<MeshReader> open_stl(const std::filesystem::path& path, const ReaderOptions& options) {
  return std::make_unique<StlReader>(path, options);
}

}  // namespace skinbank::stream::detail

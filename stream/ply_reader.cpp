// PLY reader (Turk's polygon file format): ascii, binary_little_endian and binary_big_endian; every
// scalar type under both its old (char, uchar, ...) and sized (int8, uint8, ...) names; properties in
// any order; elements other than vertex/face/tristrips skipped. Vertex colours (red, green, blue and
// optionally alpha, all uchar or all float), normals (nx, ny, nz; float, or double as Open3D writes them,
// kept as float like the positions), float texture coordinates per
// vertex (s/t, u/v, texture_u/texture_v, texture_s/texture_t) or per face corner (a float list
// `texcoord` of the face element) and the texture named by `comment TextureFile` are read on request;
// other properties are skipped and named. The header is parsed once; vertices
// and faces are then two independent streaming passes, each with its own 1 MiB buffer, so memory does
// not grow with the file. Every count and list length is checked against the bytes left in the file
// before it is used, so a hostile header cannot make the reader allocate or loop for long.
#include <algorithm>
#include <bit>
#include <cfloat>
#include <cstring>
#include <limits>
#include <optional>

#include "stream/detail/byte_source.h"
#include "stream/detail/readers.h"

namespace skinbank::stream::detail {
namespace {

enum class Scalar : std::uint8_t { I8, U8, I16, U16, I32, U32, F32, F64 };
constexpr std::size_t kScalarSize[] = {1, 1, 2, 2, 4, 4, 4, 8};
std::size_t size_of(Scalar t) { return kScalarSize[static_cast<int>(t)]; }
bool is_integer(Scalar t) { return t < Scalar::F32; }

std::optional<Scalar> parse_scalar(std::string_view s) {
  if (s == "char" || s == "int8") return Scalar::I8;
  if (s == "uchar" || s == "uint8") return Scalar::U8;
  if (s == "short" || s == "int16") return Scalar::I16;
  if (s == "ushort" || s == "uint16") return Scalar::U16;
  if (s == "int" || s == "int32") return Scalar::I32;
  if (s == "uint" || s == "uint32") return Scalar::U32;
  if (s == "float" || s == "float32") return Scalar::F32;
  if (s == "double" || s == "float64") return Scalar::F64;
  return std::nullopt;
}

struct Property {
  std::string name;
  Scalar type = Scalar::F32;  //!< the value type, or the item type of a list
  bool is_list = false;
  Scalar count_type = Scalar::U8;
};

enum class ElementKind { Other, Vertex, Faces, Strips };

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
  ElementKind kind = ElementKind::Other;
  int list_prop = -1;            //!< the index list of a face/tristrips element
  bool fixed_size = true;        //!< no list properties
  std::size_t record_bytes = 0;  //!< binary size of a record (lists counted with zero items)
};

enum class Encoding { Ascii, LittleEndian, BigEndian };

// A polygon with more corners than this is treated as corrupt rather than allocated for.
constexpr std::uint64_t kMaxFaceCorners = 1024;
// Keeps a binary record well inside the buffer and bounds header-driven work.
constexpr std::size_t kMaxProperties = 1024;

template <class U>
U load_bits(const std::byte* p, bool swap) {
  U u;
  std::memcpy(&u, p, sizeof(U));
  if (swap) {
    if constexpr (sizeof(U) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(U) == 8) u = __builtin_bswap64(u);
  }
  return u;
}

double load_double(Scalar t, const std::byte* p, bool swap) {
  switch (t) {
    case Scalar::I8:
      return static_cast<std::int8_t>(p[0]);
    case Scalar::U8:
      return static_cast<std::uint8_t>(p[0]);
    case Scalar::I16:
      return static_cast<std::int16_t>(load_bits<std::uint16_t>(p, swap));
    case Scalar::U16:
      return load_bits<std::uint16_t>(p, swap);
    case Scalar::I32:
      return static_cast<std::int32_t>(load_bits<std::uint32_t>(p, swap));
    case Scalar::U32:
      return load_bits<std::uint32_t>(p, swap);
    case Scalar::F32:
      return std::bit_cast<float>(load_bits<std::uint32_t>(p, swap));
    case Scalar::F64:
      return std::bit_cast<double>(load_bits<std::uint64_t>(p, swap));
  }
  return 0;
}

std::int64_t load_int(Scalar t, const std::byte* p, bool swap) {
  switch (t) {
    case Scalar::I8:
      return static_cast<std::int8_t>(p[0]);
    case Scalar::U8:
      return static_cast<std::uint8_t>(p[0]);
    case Scalar::I16:
      return static_cast<std::int16_t>(load_bits<std::uint16_t>(p, swap));
    case Scalar::U16:
      return load_bits<std::uint16_t>(p, swap);
    case Scalar::I32:
      return static_cast<std::int32_t>(load_bits<std::uint32_t>(p, swap));
    case Scalar::U32:
      return load_bits<std::uint32_t>(p, swap);
    default:
      return 0;  // float index/count types are rejected in the header
  }
}

bool int_in_range(Scalar t, std::int64_t v) {
  switch (t) {
    case Scalar::I8:
      return v >= -128 && v <= 127;
    case Scalar::U8:
      return v >= 0 && v <= 255;
    case Scalar::I16:
      return v >= -32768 && v <= 32767;
    case Scalar::U16:
      return v >= 0 && v <= 65535;
    case Scalar::I32:
      return v >= std::numeric_limits<std::int32_t>::min() && v <= std::numeric_limits<std::int32_t>::max();
    case Scalar::U32:
      return v >= 0 && v <= std::numeric_limits<std::uint32_t>::max();
    default:
      return true;
  }
}

//! Triangle-strip decoding: triangle k of a run (v0 v1 v2 ...) is (v_k, v_k+1, v_k+2) for even k and
//! (v_k+1, v_k, v_k+2) for odd k, so every triangle keeps the strip's orientation; -1 ends a run.
//! Degenerate triangles (a repeated index, used to stitch runs) advance the parity but are not emitted.
struct StripDecoder {
  std::uint32_t a = 0, b = 0;
  std::uint64_t run = 0;  //!< indices seen in the current run
  void restart() { run = 0; }
  bool push(std::uint32_t c, Tri& tri) {
    bool emit = false;
    if (run >= 2) {
      const bool odd = (run - 2) & 1;
      tri = odd ? Tri{b, a, c} : Tri{a, b, c};
      emit = a != b && b != c && a != c;
    }
    a = b;
    b = c;
    ++run;
    return emit;
  }
};

class PlyReader final : public MeshReader {
 public:
  PlyReader(const std::filesystem::path& path, const ReaderOptions& options)
      : vsrc_(std::make_unique<ByteSource>(path)) {
    info_.path = path;
    info_.format = MeshFormat::Ply;
    info_.file_size = vsrc_->size();
    parse_header(options);
  }

  std::size_t read_vertices(std::span<Vec3f> out) override { return read_vertex_block(out, nullptr); }
  std::size_t read_vertices_and_attributes(std::span<Vec3f> out, VertexAttributes& attributes) override {
    attributes.clear();
    return read_vertex_block(out, info_.attributes.any() ? &attributes : nullptr);
  }
  std::size_t read_triangles_and_texcoords(std::vector<Tri>& out, std::vector<CornerTexCoords>& texcoords,
                                           std::size_t max_triangles) override {
    corner_out_ = info_.attributes.texcoords == TexCoordKind::PerCorner ? &texcoords : nullptr;
    const std::size_t n = read_triangles(out, max_triangles);
    corner_out_ = nullptr;
    return n;
  }
  void rewind_vertices() override { v_started_ = false; }
  std::size_t read_triangles(std::vector<Tri>& out, std::size_t max_triangles) override;
  void rewind_triangles() override { f_started_ = false; }

 private:
  [[noreturn]] void header_fail(const std::string& problem) const {
    throw FormatError(vsrc_->file(), FormatError::Unit::Line, vsrc_->line() - 1, problem);
  }
  [[noreturn]] void fail(const ByteSource& s, const std::string& problem) const {
    if (enc_ == Encoding::Ascii) throw FormatError(s.file(), FormatError::Unit::Line, s.line(), problem);
    throw FormatError(s.file(), FormatError::Unit::Byte, s.tell(), problem);
  }

  void parse_header(const ReaderOptions& options);
  //! Sets vertex_role_, face_texcoord_prop_ and info_.attributes from the parsed elements.
  void find_attributes(const std::string& texture_file);
  int face_elem_with_texcoords_ = -1;
  void check_counts(const ReaderOptions& options);

  std::string_view next_token(ByteSource& s, const char* what) {
    std::string_view tok;
    const auto st = s.token(tok);
    if (st == ByteSource::LineStatus::End)
      fail(s, std::string("file ends inside the data (expected ") + what + ")");
    if (st == ByteSource::LineStatus::TooLong) fail(s, "token too long");
    return tok;
  }
  const std::byte* next_bytes(ByteSource& s, std::size_t n, const char* what) {
    const std::byte* p = s.peek(n);
    if (!p) fail(s, std::string("file ends inside the data (expected ") + what + ")");
    s.consume(n);
    return p;
  }
  double read_double(ByteSource& s, Scalar t) {
    if (enc_ != Encoding::Ascii) return load_double(t, next_bytes(s, size_of(t), "a value"), swap_);
    const std::string_view tok = next_token(s, "a value");
    if (is_integer(t)) {
      std::int64_t v;
      if (!parse_int(tok, v) || !int_in_range(t, v)) fail(s, "malformed integer '" + std::string(tok) + "'");
      return static_cast<double>(v);
    }
    double v;
    if (!parse_double(tok, v)) fail(s, "malformed number '" + std::string(tok) + "'");
    return v;
  }
  std::int64_t read_int(ByteSource& s, Scalar t, const char* what) {
    if (enc_ != Encoding::Ascii) return load_int(t, next_bytes(s, size_of(t), what), swap_);
    const std::string_view tok = next_token(s, what);
    std::int64_t v;
    if (!parse_int(tok, v) || !int_in_range(t, v)) fail(s, "malformed integer '" + std::string(tok) + "'");
    return v;
  }
  //! A list length, checked against the bytes left (and the polygon cap for faces).
  std::uint64_t read_list_length(ByteSource& s, const Property& p, std::uint64_t cap) {
    const std::int64_t n = read_int(s, p.count_type, "a list length");
    if (n < 0) fail(s, "negative list length " + std::to_string(n));
    const auto un = static_cast<std::uint64_t>(n);
    const std::uint64_t fits =
        enc_ == Encoding::Ascii ? s.remaining() / 2 + 1 : s.remaining() / size_of(p.type);
    if (un > fits) fail(s, "list length " + std::to_string(un) + " exceeds the bytes left in the file");
    if (un > cap)
      fail(s, "list length " + std::to_string(un) + " exceeds the limit of " + std::to_string(cap));
    return un;
  }
  void skip_value(ByteSource& s, Scalar t) {
    if (enc_ != Encoding::Ascii) {
      next_bytes(s, size_of(t), "a value");
    } else {
      read_double(s, t);  // ascii values are validated even when unused
    }
  }
  void skip_property(ByteSource& s, const Property& p) {
    if (!p.is_list) return skip_value(s, p.type);
    const std::uint64_t n = read_list_length(s, p, std::numeric_limits<std::uint64_t>::max());
    if (enc_ != Encoding::Ascii) {
      if (!s.skip(n * size_of(p.type))) fail(s, "file ends inside a list");
    } else {
      for (std::uint64_t i = 0; i < n; ++i) skip_value(s, p.type);
    }
  }
  void skip_element(ByteSource& s, const Element& e) {
    if (enc_ != Encoding::Ascii && e.fixed_size) {
      // Fits: checked against the file size in check_counts().
      if (!s.skip(e.count * e.record_bytes)) fail(s, "file ends inside element '" + e.name + "'");
      return;
    }
    for (std::uint64_t r = 0; r < e.count; ++r)
      for (const Property& p : e.props) skip_property(s, p);
  }
  std::uint32_t checked_index(ByteSource& s, std::int64_t v) const {
    if (v < 0 || static_cast<std::uint64_t>(v) >= info_.vertex_count)
      fail(s,
           "vertex index " + std::to_string(v) + " outside [0, " + std::to_string(info_.vertex_count) + ")");
    return static_cast<std::uint32_t>(v);
  }
  Vec3f checked_vertex(ByteSource& s, double x, double y, double z) const {
    constexpr double kMax = FLT_MAX;
    if (!(std::fabs(x) <= kMax && std::fabs(y) <= kMax && std::fabs(z) <= kMax))
      fail(s, "non-finite or out-of-range vertex coordinate");
    return {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)};
  }

  std::size_t read_vertex_block(std::span<Vec3f> out, VertexAttributes* attributes);
  //! Appends the attributes of the binary records at p (k of them, record_bytes apart).
  void binary_attributes(const std::byte* p, std::size_t k, VertexAttributes& a) const;
  void start_vertex_pass();
  void start_face_pass();
  std::size_t continue_record(std::vector<Tri>& out, std::size_t budget);
  std::size_t fast_triangles(const Element& e, std::vector<Tri>& out, std::size_t budget);

  std::unique_ptr<ByteSource> vsrc_;  //!< header, then the vertex pass
  std::unique_ptr<ByteSource> fsrc_;  //!< the face pass
  Encoding enc_ = Encoding::Ascii;
  bool swap_ = false;
  std::vector<Element> elems_;
  std::uint64_t data_offset_ = 0, data_line_ = 1;
  int vertex_elem_ = -1;
  int last_face_elem_ = -1;
  int px_ = -1, py_ = -1, pz_ = -1;
  std::size_t off_x_ = 0, off_y_ = 0, off_z_ = 0;  //!< byte offsets in a fixed-size binary record
  bool xyz_float_only_ = false;                    //!< binary record is exactly float x, y, z
  //! Per vertex property: what it is for the attributes (kNone, a colour channel 0-3, kNormal + axis,
  //! kTexCoord + 0/1), and its byte offset in a fixed-size binary record.
  static constexpr std::int8_t kNone = -1, kNormal = 4, kTexCoord = 7;
  std::vector<std::int8_t> vertex_role_;
  std::vector<std::size_t> vertex_offset_;
  int face_texcoord_prop_ = -1;  //!< the kept `texcoord` list of the face element, or -1
  std::vector<CornerTexCoords>* corner_out_ = nullptr;  //!< where read_triangles puts corner texcoords
  std::vector<float> polygon_uv_;

  bool v_started_ = false;
  std::uint64_t v_read_ = 0;

  bool f_started_ = false;
  std::size_t f_elem_ = 0;
  std::uint64_t f_left_ = 0;  //!< records left in elems_[f_elem_]
  bool in_record_ = false;
  std::size_t f_prop_ = 0;
  bool list_open_ = false;
  std::uint64_t list_left_ = 0;
  std::vector<std::uint32_t> polygon_;
  StripDecoder strip_;
};

void PlyReader::parse_header(const ReaderOptions& options) {
  ByteSource& s = *vsrc_;
  std::string texture_file;
  std::string_view line;
  auto next_line = [&]() {
    const auto st = s.read_line(line);
    if (st == ByteSource::LineStatus::End) header_fail("file ends inside the header (no end_header)");
    if (st == ByteSource::LineStatus::TooLong) header_fail("header line too long");
  };
  next_line();
  if (line != "ply") header_fail("not a PLY file (first line is not 'ply')");
  next_line();
  {
    std::string_view rest = line;
    const auto kw = next_word(rest), fmt = next_word(rest), ver = next_word(rest);
    if (kw != "format" || ver.empty() || !next_word(rest).empty()) header_fail("malformed format line");
    if (fmt == "ascii")
      enc_ = Encoding::Ascii;
    else if (fmt == "binary_little_endian")
      enc_ = Encoding::LittleEndian;
    else if (fmt == "binary_big_endian")
      enc_ = Encoding::BigEndian;
    else
      header_fail("unknown PLY format '" + std::string(fmt) + "'");
    swap_ = (enc_ == Encoding::LittleEndian) != (std::endian::native == std::endian::little) &&
            enc_ != Encoding::Ascii;
  }
  for (;;) {
    next_line();
    std::string_view rest = line;
    const auto kw = next_word(rest);
    if (kw == "comment") {
      // MeshLab's convention for the texture image of the texture coordinates.
      if (next_word(rest) == "TextureFile") {
        std::string_view name = rest;
        while (!name.empty() && is_blank(name.front())) name.remove_prefix(1);
        while (!name.empty() && is_blank(name.back())) name.remove_suffix(1);
        texture_file = std::string(name);
      }
      continue;
    }
    if (kw.empty() || kw == "obj_info") continue;
    if (kw == "end_header") break;
    if (kw == "element") {
      Element e;
      e.name = std::string(next_word(rest));
      const auto count = next_word(rest);
      if (e.name.empty() || !parse_int(count, e.count) || !next_word(rest).empty())
        header_fail("malformed element line");
      elems_.push_back(std::move(e));
      continue;
    }
    if (kw == "property") {
      if (elems_.empty()) header_fail("property before any element");
      Element& e = elems_.back();
      if (e.props.size() >= kMaxProperties) header_fail("too many properties in element '" + e.name + "'");
      Property p;
      auto t = next_word(rest);
      if (t == "list") {
        p.is_list = true;
        const auto ct = parse_scalar(next_word(rest));
        const auto it = parse_scalar(next_word(rest));
        if (!ct || !it) header_fail("unknown type in list property");
        if (!is_integer(*ct)) header_fail("list length type must be an integer type");
        p.count_type = *ct;
        p.type = *it;
      } else {
        const auto st = parse_scalar(t);
        if (!st) header_fail("unknown property type '" + std::string(t) + "'");
        p.type = *st;
      }
      p.name = std::string(next_word(rest));
      if (p.name.empty() || !next_word(rest).empty()) header_fail("malformed property line");
      e.props.push_back(std::move(p));
      continue;
    }
    header_fail("unknown header keyword '" + std::string(kw) + "'");
  }
  data_offset_ = s.tell();
  data_line_ = s.line();

  for (std::size_t i = 0; i < elems_.size(); ++i) {
    Element& e = elems_[i];
    for (const Property& p : e.props) {
      e.record_bytes += p.is_list ? size_of(p.count_type) : size_of(p.type);
      if (p.is_list) e.fixed_size = false;
    }
    auto find = [&](std::string_view name) -> int {
      for (std::size_t k = 0; k < e.props.size(); ++k)
        if (e.props[k].name == name) return int(k);
      return -1;
    };
    if (e.name == "vertex") {
      if (vertex_elem_ >= 0) header_fail("more than one vertex element");
      vertex_elem_ = int(i);
      e.kind = ElementKind::Vertex;
      px_ = find("x"), py_ = find("y"), pz_ = find("z");
      if (px_ < 0 || py_ < 0 || pz_ < 0) header_fail("vertex element lacks x, y or z");
      for (int k : {px_, py_, pz_})
        if (e.props[k].is_list) header_fail("vertex coordinate is a list");
    } else if (e.name == "face" || e.name == "tristrips") {
      e.kind = e.name == "face" ? ElementKind::Faces : ElementKind::Strips;
      e.list_prop = find("vertex_indices");
      if (e.list_prop < 0) e.list_prop = find("vertex_index");
      if (e.list_prop < 0 || !e.props[e.list_prop].is_list)
        header_fail("element '" + e.name + "' lacks a vertex_indices list");
      if (!is_integer(e.props[e.list_prop].type)) header_fail("vertex index type must be an integer type");
      last_face_elem_ = int(i);
      info_.face_records += e.count;
    }
  }
  if (vertex_elem_ < 0) header_fail("no vertex element");
  find_attributes(texture_file);
  // Everything but the positions and the index lists is skipped by read_vertices/read_triangles:
  // named for the caller's warning, and what the attribute readers skip too.
  for (std::size_t i = 0; i < elems_.size(); ++i) {
    const Element& e = elems_[i];
    std::string names, unread;
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const bool kept = e.kind == ElementKind::Vertex  ? (int(k) == px_ || int(k) == py_ || int(k) == pz_)
                        : e.kind == ElementKind::Other ? false
                                                       : int(k) == e.list_prop;
      const bool attribute = (e.kind == ElementKind::Vertex && vertex_role_[k] != kNone) ||
                             (int(i) == face_elem_with_texcoords_ && int(k) == face_texcoord_prop_);
      if (!kept) names += (names.empty() ? "" : ", ") + e.props[k].name;
      if (!kept && !attribute) unread += (unread.empty() ? "" : ", ") + e.props[k].name;
    }
    if (e.kind == ElementKind::Other) {
      info_.ignored.push_back("element " + e.name + " (" + std::to_string(e.count) + ")");
      info_.unreadable.push_back(info_.ignored.back());
    } else {
      if (!names.empty()) info_.ignored.push_back(e.name + " properties " + names);
      if (!unread.empty()) info_.unreadable.push_back(e.name + " properties " + unread);
    }
  }
  const Element& v = elems_[vertex_elem_];
  info_.vertex_count = v.count;
  if (enc_ != Encoding::Ascii && v.fixed_size) {
    std::size_t off = 0;
    vertex_offset_.assign(v.props.size(), 0);
    for (std::size_t k = 0; k < v.props.size(); ++k) {
      vertex_offset_[k] = off;
      if (int(k) == px_) off_x_ = off;
      if (int(k) == py_) off_y_ = off;
      if (int(k) == pz_) off_z_ = off;
      off += size_of(v.props[k].type);
    }
    xyz_float_only_ =
        v.props.size() == 3 && px_ == 0 && py_ == 1 && pz_ == 2 &&
        std::all_of(v.props.begin(), v.props.end(), [](const Property& p) { return p.type == Scalar::F32; });
  }
  check_counts(options);
}

void PlyReader::find_attributes(const std::string& texture_file) {
  const Element& v = elems_[vertex_elem_];
  vertex_role_.assign(v.props.size(), kNone);
  auto find = [&](std::string_view name) -> int {
    for (std::size_t k = 0; k < v.props.size(); ++k)
      if (v.props[k].name == name && !v.props[k].is_list) return int(k);
    return -1;
  };
  AttributeLayout& a = info_.attributes;
  // Colours: all channels of one type, 8-bit or float (other types would not round-trip as stored).
  const int r = find("red"), g = find("green"), b = find("blue"), al = find("alpha");
  if (r >= 0 && g >= 0 && b >= 0) {
    const Scalar t = v.props[r].type;
    if ((t == Scalar::U8 || t == Scalar::F32) && v.props[g].type == t && v.props[b].type == t &&
        (al < 0 || v.props[al].type == t)) {
      a.colour = t == Scalar::U8 ? ColourType::UInt8 : ColourType::Float32;
      a.colour_channels = al >= 0 ? 4 : 3;
      vertex_role_[r] = 0, vertex_role_[g] = 1, vertex_role_[b] = 2;
      if (al >= 0) vertex_role_[al] = 3;
    }
  }
  // Normals in float or double: a double normal rounded to float is still the same direction, as the
  // positions (read as float whatever their type) are the same points.
  const int nx = find("nx"), ny = find("ny"), nz = find("nz");
  const auto real = [&](int k) { return v.props[k].type == Scalar::F32 || v.props[k].type == Scalar::F64; };
  if (nx >= 0 && ny >= 0 && nz >= 0 && real(nx) && real(ny) && real(nz)) {
    a.normals = true;
    vertex_role_[nx] = kNormal, vertex_role_[ny] = kNormal + 1, vertex_role_[nz] = kNormal + 2;
  }
  for (const auto& [su, sv] : {std::pair{"s", "t"}, std::pair{"u", "v"}, std::pair{"texture_u", "texture_v"},
                               std::pair{"texture_s", "texture_t"}}) {
    const int pu = find(su), pv = find(sv);
    if (pu >= 0 && pv >= 0 && v.props[pu].type == Scalar::F32 && v.props[pv].type == Scalar::F32) {
      a.texcoords = TexCoordKind::PerVertex;
      vertex_role_[pu] = kTexCoord, vertex_role_[pv] = kTexCoord + 1;
      break;
    }
  }
  if (a.texcoords == TexCoordKind::None) {
    // Per corner: one face element (no strips) with a float list `texcoord`.
    int faces = -1, count = 0;
    for (std::size_t i = 0; i < elems_.size(); ++i)
      if (elems_[i].kind == ElementKind::Faces || elems_[i].kind == ElementKind::Strips) {
        ++count;
        if (elems_[i].kind == ElementKind::Faces) faces = int(i);
      }
    if (count == 1 && faces >= 0) {
      const Element& f = elems_[faces];
      for (std::size_t k = 0; k < f.props.size(); ++k)
        if (f.props[k].name == "texcoord" && f.props[k].is_list && f.props[k].type == Scalar::F32) {
          face_elem_with_texcoords_ = faces;
          face_texcoord_prop_ = int(k);
          a.texcoords = TexCoordKind::PerCorner;
        }
    }
  }
  if (a.texcoords != TexCoordKind::None) a.texture = texture_file;
}

void PlyReader::check_counts(const ReaderOptions& options) {
  // Every record needs at least record_bytes (binary: lists with zero items) or two bytes per property
  // (ascii: a digit and a separator), so the declared counts must fit in the bytes after the header.
  // Checked by division, so counts near 2^64 cannot overflow.
  const std::uint64_t data_bytes = info_.file_size - data_offset_;
  std::uint64_t budget = enc_ == Encoding::Ascii ? data_bytes + 1 : data_bytes;
  for (const Element& e : elems_) {
    if (e.count > options.max_elements)
      header_fail("element '" + e.name + "' count " + std::to_string(e.count) + " exceeds the limit of " +
                  std::to_string(options.max_elements));
    if (e.count == 0) continue;
    if (e.props.empty()) header_fail("element '" + e.name + "' has records but no properties");
    const std::uint64_t min_record = enc_ == Encoding::Ascii ? 2 * e.props.size() : e.record_bytes;
    if (e.count > budget / min_record)
      throw FormatError(
          vsrc_->file(), enc_ == Encoding::Ascii ? FormatError::Unit::Line : FormatError::Unit::Byte,
          enc_ == Encoding::Ascii ? data_line_ : data_offset_,
          "element '" + e.name + "' declares " + std::to_string(e.count) + " records, more than the " +
              std::to_string(data_bytes) + " bytes of data can hold");
    budget -= e.count * min_record;
  }
}

void PlyReader::start_vertex_pass() {
  vsrc_->seek(data_offset_, data_line_);
  for (int i = 0; i < vertex_elem_; ++i) skip_element(*vsrc_, elems_[i]);
  v_read_ = 0;
  v_started_ = true;
}

void PlyReader::binary_attributes(const std::byte* p, std::size_t k, VertexAttributes& a) const {
  const Element& e = elems_[vertex_elem_];
  const AttributeLayout& l = info_.attributes;
  const std::size_t rec = e.record_bytes;
  const std::size_t channels = std::size_t(l.colour_channels);
  const std::size_t c0 = a.colour_u8.size(), f0 = a.colour_f32.size(), n0 = a.normals.size(),
                    t0 = a.texcoords.size();
  if (l.colour == ColourType::UInt8) a.colour_u8.resize(c0 + k * channels);
  if (l.colour == ColourType::Float32) a.colour_f32.resize(f0 + k * channels);
  if (l.normals) a.normals.resize(n0 + k);
  if (l.texcoords == TexCoordKind::PerVertex) a.texcoords.resize(t0 + k);
  const auto f32 = [&](const std::byte* q) {
    return std::bit_cast<float>(load_bits<std::uint32_t>(q, swap_));
  };
  for (std::size_t prop = 0; prop < e.props.size(); ++prop) {
    const int role = vertex_role_[prop];
    if (role == kNone) continue;
    const std::byte* q = p + vertex_offset_[prop];
    for (std::size_t i = 0; i < k; ++i, q += rec) {
      if (role < kNormal) {
        if (l.colour == ColourType::UInt8)
          a.colour_u8[c0 + i * channels + std::size_t(role)] = static_cast<std::uint8_t>(q[0]);
        else
          a.colour_f32[f0 + i * channels + std::size_t(role)] = f32(q);
      } else if (role < kTexCoord) {
        Vec3f& n = a.normals[n0 + i];
        const Scalar t = e.props[prop].type;
        const float x = t == Scalar::F32 ? f32(q) : float(load_double(t, q, swap_));
        (role == kNormal ? n.x : role == kNormal + 1 ? n.y : n.z) = x;
      } else {
        a.texcoords[t0 + i][std::size_t(role - kTexCoord)] = f32(q);
      }
    }
  }
}

std::size_t PlyReader::read_vertex_block(std::span<Vec3f> out, VertexAttributes* attributes) {
  if (!v_started_) start_vertex_pass();
  ByteSource& s = *vsrc_;
  const Element& e = elems_[vertex_elem_];
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(out.size(), e.count - v_read_));
  std::size_t done = 0;
  if (enc_ != Encoding::Ascii && e.fixed_size) {
    // Fast path: whole records straight from the buffer, as many as fit at a time.
    const std::size_t rec = e.record_bytes;
    const std::size_t per_batch = std::max<std::size_t>(1, s.buffer_size() / rec);
    const Scalar tx = e.props[px_].type, ty = e.props[py_].type, tz = e.props[pz_].type;
    while (done < n) {
      const std::size_t k = std::min(per_batch, n - done);
      const std::byte* p = s.peek(k * rec);
      if (!p) {
        // Report the first record that is cut off.
        const std::uint64_t whole = s.remaining() / rec;
        s.skip(whole * rec);
        fail(s, "file ends inside vertex " + std::to_string(v_read_ + done + whole) + " of " +
                    std::to_string(e.count));
      }
      Vec3f* dst = out.data() + done;
      if (xyz_float_only_) {
        std::memcpy(static_cast<void*>(dst), p, k * 12);
        if (swap_) {
          auto* w = reinterpret_cast<std::uint32_t*>(static_cast<void*>(dst));
          for (std::size_t i = 0; i < 3 * k; ++i) w[i] = __builtin_bswap32(w[i]);
        }
        for (std::size_t i = 0; i < k; ++i)
          if (!is_finite(dst[i])) {
            s.consume(i * rec);
            fail(s, "non-finite coordinate in vertex " + std::to_string(v_read_ + done + i));
          }
      } else {
        for (std::size_t i = 0; i < k; ++i) {
          const std::byte* r = p + i * rec;
          const double x = load_double(tx, r + off_x_, swap_), y = load_double(ty, r + off_y_, swap_),
                       z = load_double(tz, r + off_z_, swap_);
          constexpr double kMax = FLT_MAX;
          if (!(std::fabs(x) <= kMax && std::fabs(y) <= kMax && std::fabs(z) <= kMax)) {
            s.consume(i * rec);
            fail(s, "non-finite or out-of-range coordinate in vertex " + std::to_string(v_read_ + done + i));
          }
          dst[i] = {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)};
        }
      }
      if (attributes) binary_attributes(p, k, *attributes);
      s.consume(k * rec);
      done += k;
    }
  } else {
    const AttributeLayout& l = info_.attributes;
    const std::size_t channels = std::size_t(l.colour_channels);
    for (; done < n; ++done) {
      double xyz[3] = {0, 0, 0};
      if (attributes) {
        if (l.colour == ColourType::UInt8)
          attributes->colour_u8.resize(attributes->colour_u8.size() + channels);
        if (l.colour == ColourType::Float32)
          attributes->colour_f32.resize(attributes->colour_f32.size() + channels);
        if (l.normals) attributes->normals.emplace_back();
        if (l.texcoords == TexCoordKind::PerVertex) attributes->texcoords.emplace_back();
      }
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        const int c = int(k) == px_ ? 0 : int(k) == py_ ? 1 : int(k) == pz_ ? 2 : -1;
        const int role = attributes ? vertex_role_[k] : kNone;
        if (c >= 0) {
          xyz[c] = read_double(s, p.type);
        } else if (role == kNone) {
          skip_property(s, p);
        } else {
          // Attribute values are uchar (read exactly as integers) or float (a float's text, or bits).
          const double x = read_double(s, p.type);
          if (role < kNormal) {
            if (l.colour == ColourType::UInt8)
              attributes->colour_u8[attributes->colour_u8.size() - channels + std::size_t(role)] =
                  static_cast<std::uint8_t>(x);
            else
              attributes->colour_f32[attributes->colour_f32.size() - channels + std::size_t(role)] = float(x);
          } else if (role < kTexCoord) {
            Vec3f& nv = attributes->normals.back();
            (role == kNormal ? nv.x : role == kNormal + 1 ? nv.y : nv.z) = float(x);
          } else {
            attributes->texcoords.back()[std::size_t(role - kTexCoord)] = float(x);
          }
        }
      }
      out[done] = checked_vertex(s, xyz[0], xyz[1], xyz[2]);
    }
  }
  v_read_ += done;
  return done;
}

void PlyReader::start_face_pass() {
  if (!fsrc_) fsrc_ = std::make_unique<ByteSource>(info_.path);
  fsrc_->seek(data_offset_, data_line_);
  f_elem_ = 0;
  f_left_ = elems_.empty() ? 0 : elems_[0].count;
  in_record_ = false;
  list_open_ = false;
  f_started_ = true;
}

std::size_t PlyReader::read_triangles(std::vector<Tri>& out, std::size_t max_triangles) {
  if (!f_started_) start_face_pass();
  ByteSource& s = *fsrc_;
  std::size_t appended = 0;
  while (appended < max_triangles && int(f_elem_) <= last_face_elem_) {
    const Element& e = elems_[f_elem_];
    if (e.kind != ElementKind::Faces && e.kind != ElementKind::Strips) {
      skip_element(s, e);
      f_left_ = 0;
    }
    if (!in_record_ && e.kind == ElementKind::Faces && !corner_out_) {
      appended += fast_triangles(e, out, max_triangles - appended);
      if (appended >= max_triangles) break;
    }
    if (!in_record_) {
      if (f_left_ == 0) {
        ++f_elem_;
        if (f_elem_ < elems_.size()) f_left_ = elems_[f_elem_].count;
        continue;
      }
      --f_left_;
      in_record_ = true;
      f_prop_ = 0;
      list_open_ = false;
    }
    appended += continue_record(out, max_triangles - appended);
  }
  return appended;
}

std::size_t PlyReader::fast_triangles(const Element& e, std::vector<Tri>& out, std::size_t budget) {
  // Binary records that are just a list of three 32-bit indices (what scanners and skinbank write),
  // decoded straight from the buffer. Anything else (a polygon, an index out of range, the end of
  // the file) stops here and goes through continue_record, which reports errors at their offset.
  if (enc_ == Encoding::Ascii || e.props.size() != 1 || e.list_prop != 0) return 0;
  const Property& p = e.props[0];
  if (size_of(p.type) != 4) return 0;
  ByteSource& s = *fsrc_;
  const std::size_t csz = size_of(p.count_type), rec = csz + 12;
  const std::uint64_t nv = info_.vertex_count;
  const bool is_signed = p.type == Scalar::I32;
  std::size_t done = 0;
  while (done < budget && f_left_ > 0) {
    const std::size_t k =
        std::size_t(std::min<std::uint64_t>({f_left_, budget - done, s.buffer_size() / rec}));
    const std::byte* b = k > 0 ? s.peek(k * rec) : nullptr;
    if (!b) break;
    std::size_t i = 0;
    for (; i < k; ++i) {
      const std::byte* r = b + i * rec;
      if (load_int(p.count_type, r, swap_) != 3) break;
      std::uint32_t v[3];
      std::memcpy(v, r + csz, 12);
      if (swap_)
        for (std::uint32_t& x : v) x = __builtin_bswap32(x);
      bool ok = true;
      for (std::uint32_t x : v) ok &= (is_signed ? std::uint64_t(std::int32_t(x)) : std::uint64_t(x)) < nv;
      if (!ok) break;  // a negative signed index wraps to >= nv too
      out.push_back({v[0], v[1], v[2]});
    }
    s.consume(i * rec);
    f_left_ -= i;
    done += i;
    if (i < k) break;
  }
  return done;
}

std::size_t PlyReader::continue_record(std::vector<Tri>& out, std::size_t budget) {
  ByteSource& s = *fsrc_;
  const Element& e = elems_[f_elem_];
  std::size_t emitted = 0;
  const bool corners = corner_out_ && int(f_elem_) == face_elem_with_texcoords_;
  if (corners && f_prop_ == 0) polygon_uv_.clear();
  for (; f_prop_ < e.props.size(); ++f_prop_) {
    const Property& p = e.props[f_prop_];
    if (corners && int(f_prop_) == face_texcoord_prop_) {
      const std::uint64_t n = read_list_length(s, p, 2 * kMaxFaceCorners);
      polygon_uv_.clear();
      for (std::uint64_t i = 0; i < n; ++i) {
        const double x = read_double(s, p.type);
        polygon_uv_.push_back(float(x));
      }
      continue;
    }
    if (int(f_prop_) != e.list_prop) {
      skip_property(s, p);
      continue;
    }
    if (e.kind == ElementKind::Faces) {
      const std::uint64_t n = read_list_length(s, p, kMaxFaceCorners);
      polygon_.clear();
      for (std::uint64_t i = 0; i < n; ++i)
        polygon_.push_back(checked_index(s, read_int(s, p.type, "a vertex index")));
      // Fan triangulation keeps the polygon's orientation; fewer than three corners give nothing.
      // Corner texture coordinates go with the triangles after the whole record is read.
      if (!corners)
        for (std::size_t i = 2; i < polygon_.size(); ++i) {
          out.push_back({polygon_[0], polygon_[i - 1], polygon_[i]});
          ++emitted;
        }
      continue;
    }
    // Strips are resumable mid-list, so a single long strip (igea.ply is one) still comes in chunks.
    if (!list_open_) {
      list_left_ = read_list_length(s, p, std::numeric_limits<std::uint64_t>::max());
      list_open_ = true;
      strip_.restart();
    }
    Tri tri;
    if (enc_ != Encoding::Ascii) {
      // Binary: decode straight from the buffer, up to a buffer-full of indices at a time. The list
      // length was checked against the bytes left, so the peek fails only if the file shrank.
      const std::size_t isz = size_of(p.type);
      while (list_left_ > 0) {
        if (emitted >= budget) return emitted;  // pause; resume at this item
        const std::size_t k =
            static_cast<std::size_t>(std::min<std::uint64_t>(list_left_, s.buffer_size() / isz));
        const std::byte* b = s.peek(k * isz);
        if (!b) fail(s, "file ends inside a strip");
        std::size_t i = 0;
        for (; i < k && emitted < budget; ++i) {
          const std::int64_t v = load_int(p.type, b + i * isz, swap_);
          if (v == -1) {
            strip_.restart();
            continue;
          }
          if (v < 0 || static_cast<std::uint64_t>(v) >= info_.vertex_count) {
            s.consume(i * isz);
            checked_index(s, v);  // throws, naming this item's offset
          }
          if (strip_.push(static_cast<std::uint32_t>(v), tri)) {
            out.push_back(tri);
            ++emitted;
          }
        }
        s.consume(i * isz);
        list_left_ -= i;
      }
    }
    while (list_left_ > 0) {
      if (emitted >= budget) return emitted;  // pause; resume at this item
      const std::int64_t v = read_int(s, p.type, "a strip index");
      --list_left_;
      if (v == -1) {
        strip_.restart();
        continue;
      }
      if (strip_.push(checked_index(s, v), tri)) {
        out.push_back(tri);
        ++emitted;
      }
    }
    list_open_ = false;
  }
  if (corners) {
    if (polygon_uv_.size() != 2 * polygon_.size())
      fail(s, "face with " + std::to_string(polygon_.size()) + " corners has " +
                  std::to_string(polygon_uv_.size()) + " texcoord values, not two per corner");
    const auto uv = [&](std::size_t c, std::size_t k) { return polygon_uv_[2 * c + k]; };
    for (std::size_t i = 2; i < polygon_.size(); ++i) {
      out.push_back({polygon_[0], polygon_[i - 1], polygon_[i]});
      corner_out_->push_back({uv(0, 0), uv(0, 1), uv(i - 1, 0), uv(i - 1, 1), uv(i, 0), uv(i, 1)});
      ++emitted;
    }
  }
  in_record_ = false;
  return emitted;
}

}  // namespace

std::unique_ptr<MeshReader> open_ply(const std::filesystem::path& path, const ReaderOptions& options) {
  return std::make_unique<PlyReader>(path, options);
}

}  // namespace skinbank::stream::detail

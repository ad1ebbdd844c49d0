// SubjectReader (store/bank.h): a stored subject's attributes, base model, skin, unmapped vertices,
// faces, correction and two-stage records, each checked against the others as it is read.
#include "store/bank.h"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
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

#include "core/json_text.h"
#include "store/detail/bank_rows.h"

namespace skinbank::store {

using namespace detail;

namespace {

//! Reads a correction group; its consistency is checked by the caller.
CorrectionRecord read_correction_group(hid_t parent, const std::string& object, const OpenBank& b,
                                       CorrectionRows rows = CorrectionRows::Whole,
                                       std::uint64_t unmapped = 0) {
  GroupHandle g = open_group(parent, "correction", b.at(object));
  const hid_t h = g.get();
  const auto at = [&](const char* name) { return b.at(object + "/" + name); };
  CorrectionRecord c;
  c.neighbours = read_scalar_attribute<std::uint32_t>(h, "neighbours", b.at(object));
  if (rows == CorrectionRows::Whole) {
    c.unmapped_covered =
        read_whole<std::uint8_t, std::uint8_t>(h, "unmapped_covered", 1, at("unmapped_covered"));
    c.unmapped_cluster =
        read_whole<std::uint32_t, std::uint32_t>(h, "unmapped_cluster", 1, at("unmapped_cluster"));
  } else {
    for (const char* name : {"unmapped_covered", "unmapped_cluster"}) {
      DatasetHandle ds = open_dataset(h, name, at(name));
      const hsize_t n = std::string(name) == "unmapped_covered"
                            ? dataset_rows<std::uint8_t>(ds.get(), 1, at(name))
                            : dataset_rows<std::uint32_t>(ds.get(), 1, at(name));
      if (n != unmapped)
        throw StoreError(b.name + ": " + object + "/" + name + " has " + std::to_string(n) +
                         " rows, expected " + std::to_string(unmapped) + " (damaged bank)");
    }
  }
  c.cluster_start = read_whole<std::uint64_t, std::uint64_t>(h, "cluster_start", 1, at("cluster_start"));
  c.cluster_centers =
      read_whole<std::uint32_t, std::uint32_t>(h, "cluster_centers", 1, at("cluster_centers"));
  c.outside_centers =
      read_whole<std::uint32_t, std::uint32_t>(h, "outside_centers", 1, at("outside_centers"));
  c.center_vertex = read_whole<std::uint32_t, std::uint32_t>(h, "center_vertex", 1, at("center_vertex"));
  c.center_position = read_whole<Vec3f, float>(h, "center_position", 3, at("center_position"));
  const std::vector<std::uint32_t> tri =
      read_whole<std::uint32_t, std::uint32_t>(h, "center_triangle", 1, at("center_triangle"));
  const std::vector<Vec3f> uvd = read_whole<Vec3f, float>(h, "center_uvd", 3, at("center_uvd"));
  if (tri.size() != uvd.size())
    throw StoreError(b.name + ": " + object +
                     ": center_triangle and center_uvd differ in length (damaged bank)");
  c.center_tuple.resize(tri.size());
  for (std::size_t i = 0; i < tri.size(); ++i) c.center_tuple[i] = {tri[i], uvd[i].x, uvd[i].y, uvd[i].z};
  return c;
}

//! Which of the scan's attributes a subject has, from the datasets of its attributes group (their
//! types and columns checked; not their rows).
AttributeLayout attribute_layout(hid_t subject, const std::string& object, const std::string& texture_file,
                                 const OpenBank& b) {
  AttributeLayout l;
  const auto at = [&](const std::string& name) { return b.at(object + "/attributes/" + name); };
  if (!link_exists(subject, "attributes", b.at(object + "/attributes"))) return l;
  GroupHandle a = open_group(subject, "attributes", b.at(object + "/attributes"));
  if (link_exists(a.get(), "colour", at("colour"))) {
    DatasetHandle ds = open_dataset(a.get(), "colour", at("colour"));
    TypeHandle type(H5Dget_type(ds.get()), at("colour"), "inspect dataset");
    DataspaceHandle space(H5Dget_space(ds.get()), at("colour"), "inspect dataset");
    hsize_t dims[2] = {0, 0};
    const H5T_class_t klass = H5Tget_class(type.get());
    const std::size_t size = H5Tget_size(type.get());
    const bool u8 = klass == H5T_INTEGER && size == 1 && H5Tget_sign(type.get()) == H5T_SGN_NONE;
    const bool f32 = klass == H5T_FLOAT && size == 4;
    if ((!u8 && !f32) || H5Sget_simple_extent_ndims(space.get()) != 2 ||
        H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 || (dims[1] != 3 && dims[1] != 4))
      throw StoreError(b.name + ": dataset " + object +
                       "/attributes/colour is not (rows, 3 or 4) uint8 or float32 (damaged bank)");
    l.colour = u8 ? ColourType::UInt8 : ColourType::Float32;
    l.colour_channels = int(dims[1]);
  }
  l.normals = link_exists(a.get(), "normal", at("normal"));
  const bool per_vertex = link_exists(a.get(), "texcoord", at("texcoord"));
  const bool per_corner = link_exists(a.get(), "corner_texcoord", at("corner_texcoord"));
  if (per_vertex && per_corner)
    throw StoreError(b.name + ": " + object +
                     "/attributes holds texture coordinates both per vertex and per corner (damaged bank)");
  l.texcoords = per_vertex   ? TexCoordKind::PerVertex
                : per_corner ? TexCoordKind::PerCorner
                             : TexCoordKind::None;
  if (l.texcoords != TexCoordKind::None) l.texture = texture_file;
  return l;
}

}  // namespace

// --- SubjectReader -------------------------------------------------------------------------------

struct SubjectReader::Impl {
  std::shared_ptr<OpenBank> bank;
  std::string object;  // "/subjects/<id>"
  SubjectInfo info;
  std::vector<Vec3f> base_vertices;
  std::vector<Tri> base_faces;
  DatasetHandle triangle, uvd, mapped, unmapped_vertex, unmapped_position, faces;
  DatasetHandle correction_covered, correction_cluster;  // opened by the first read_correction_rows()
  SequentialRows<std::uint32_t> unmapped_vertex_rows;
  SequentialRows<float> unmapped_position_rows;
  AttributeLayout layout;  // the scan's attributes (attributes/*)
  DatasetHandle colour, normal, texcoord, corner_texcoord;
  std::uint64_t unmapped_count = 0;
  std::uint64_t domain_triangles = 0;       // triangles skin tuples may refer to, 0 when unknown
  std::uint64_t base_domain_triangles = 0;  // base faces * 4^domain_levels, 0 when unknown
  //! Largest |d| a mapped tuple may have: the parameter max_offset times the diagonal of the mesh
  //! whose domain the tuples are on (which bounds the domain's); infinite when not recorded.
  double max_abs_offset = INFINITY;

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

namespace {

//! SubjectReader::Impl::max_abs_offset for tuples on the domain of `mesh` (its vertices).
double offset_limit(const SubjectInfo& info, const std::vector<Vec3f>& mesh) {
  double max_offset = 0;
  try {
    const nlohmann::json params = parse_json(info.parameters_json, "parameters");
    const auto it = params.is_object() ? params.find("max_offset") : params.end();
    if (it == params.end() || !it->is_number()) return INFINITY;
    max_offset = it->get<double>();
  } catch (const FormatError&) {
    return INFINITY;  // verify reports it; the offsets are then only checked to be finite there
  }
  Box3f box;
  for (const Vec3f& p : mesh) box.add(p);
  const double limit = max_offset * double(box.diagonal()) * (1 + 1e-4);
  return std::isfinite(limit) && limit > 0 ? limit : INFINITY;
}

}  // namespace

SubjectReader::SubjectReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SubjectReader::~SubjectReader() = default;
SubjectReader::SubjectReader(SubjectReader&&) noexcept = default;

namespace {

//! The steps of Bank::open_subject over the reader being made: each opens or reads one part of the
//! subject and checks it against what was read before, so that no read later finds a row missing.
//! (A template only because the reader's Impl is private to SubjectReader and its friend Bank.)
template <class Reader>
struct ReaderOpening {
  const OpenBank& b;
  Reader& r;
  hid_t g;

  void expect_rows(hsize_t rows, const char* name, hsize_t expected) const {
    if (rows != expected)
      throw StoreError(b.name + ": " + r.object + "/" + name + " has " + std::to_string(rows) +
                       " rows, expected " + std::to_string(expected) + " (damaged bank)");
  }

  //! The attributes and the base model, its faces checked against its vertices.
  void read_header() {
    r.info = read_info(g, b.at(r.object));
    r.base_vertices = read_whole<Vec3f, float>(g, "base/vertices", 3, r.at("base/vertices"));
    r.base_faces = read_whole<Tri, std::uint32_t>(g, "base/faces", 3, r.at("base/faces"));
    for (std::size_t i = 0; i < r.base_faces.size(); ++i)
      for (std::uint32_t v : r.base_faces[i])
        if (v >= r.base_vertices.size()) r.corrupt("base/faces", i, "vertex index out of range");
  }

  //! The triangles the skin tuples may name and the largest offset they may have: the base's domain,
  //! or for a two-stage subject the simplified model's (its faces * 4^levels).
  void bound_the_tuples() {
    if (r.info.domain_levels <= 12)
      r.base_domain_triangles = std::uint64_t(r.base_faces.size()) << (2 * r.info.domain_levels);
    r.domain_triangles = r.base_domain_triangles;
    if (!link_exists(g, "two_stage", r.at("two_stage"))) {
      r.max_abs_offset = offset_limit(r.info, r.base_vertices);
      return;
    }
    GroupHandle two = open_group(g, "two_stage", r.at("two_stage"));
    const std::uint32_t levels = read_scalar_attribute<std::uint32_t>(two.get(), "levels", r.at("two_stage"));
    DatasetHandle faces = open_dataset(two.get(), "faces", r.at("two_stage/faces"));
    const hsize_t rows = dataset_rows<std::uint32_t>(faces.get(), 3, r.at("two_stage/faces"));
    r.domain_triangles = levels <= 3 ? std::uint64_t(rows) << (2 * levels) : 0;
    r.max_abs_offset =
        offset_limit(r.info, read_whole<Vec3f, float>(two.get(), "vertices", 3, r.at("two_stage/vertices")));
  }

  template <class T>
  DatasetHandle open_rows(hid_t parent, const char* name, const char* path, int cols,
                          hsize_t expected) const {
    DatasetHandle ds = open_dataset(parent, name, r.at(path));
    expect_rows(dataset_rows<T>(ds.get(), cols, r.at(path)), path, expected);
    return ds;
  }

  //! The streamed datasets: skin, unmapped vertices, faces, each of the length the attributes say.
  void open_streams() {
    const SubjectInfo& info = r.info;
    r.triangle = open_rows<std::uint32_t>(g, "skin/triangle", "skin/triangle", 1, info.vertex_count);
    r.uvd = open_rows<float>(g, "skin/uvd", "skin/uvd", 3, info.vertex_count);
    r.mapped = open_rows<std::uint8_t>(g, "skin/mapped", "skin/mapped", 1, info.vertex_count);
    r.unmapped_count = info.vertex_count - info.mapped_count;
    r.unmapped_vertex =
        open_rows<std::uint32_t>(g, "unmapped/vertex", "unmapped/vertex", 1, r.unmapped_count);
    r.unmapped_position = open_rows<float>(g, "unmapped/position", "unmapped/position", 3, r.unmapped_count);
    r.faces = open_rows<std::uint32_t>(g, "faces", "faces", 3, info.triangle_count);
  }

  //! The scan's attributes: an absent group (or dataset) is an attribute the subject does not have.
  void open_scan_attributes() {
    const SubjectInfo& info = r.info;
    r.layout = attribute_layout(g, r.object, info.texture_file, b);
    if (!r.layout.any()) return;
    GroupHandle a = open_group(g, "attributes", r.at("attributes"));
    const auto open_column = [&](const char* name, int cols, std::size_t element, hsize_t rows,
                                 DatasetHandle& ds) {
      const std::string path = std::string("attributes/") + name;
      ds = element == 1 ? this->template open_rows<std::uint8_t>(a.get(), name, path.c_str(), cols, rows)
                        : this->template open_rows<float>(a.get(), name, path.c_str(), cols, rows);
      check_fully_stored(ds.get(), rows, element * std::size_t(cols), r.at(path.c_str()));
    };
    const AttributeLayout& l = r.layout;
    if (l.colour != ColourType::None)
      open_column("colour", l.colour_channels, l.colour == ColourType::UInt8 ? 1 : 4, info.vertex_count,
                  r.colour);
    if (l.normals) open_column("normal", 3, 4, info.vertex_count, r.normal);
    if (l.texcoords == TexCoordKind::PerVertex) open_column("texcoord", 2, 4, info.vertex_count, r.texcoord);
    if (l.texcoords == TexCoordKind::PerCorner)
      open_column("corner_texcoord", 6, 4, info.triangle_count, r.corner_texcoord);
  }

  //! The rows just checked against the attributes must also be in the file before any is read.
  void check_streams_stored() const {
    const SubjectInfo& info = r.info;
    check_fully_stored(r.triangle.get(), info.vertex_count, 4, r.at("skin/triangle"));
    check_fully_stored(r.uvd.get(), info.vertex_count, 12, r.at("skin/uvd"));
    check_fully_stored(r.mapped.get(), info.vertex_count, 1, r.at("skin/mapped"));
    check_fully_stored(r.unmapped_vertex.get(), r.unmapped_count, 4, r.at("unmapped/vertex"));
    check_fully_stored(r.unmapped_position.get(), r.unmapped_count, 12, r.at("unmapped/position"));
    check_fully_stored(r.faces.get(), info.triangle_count, 12, r.at("faces"));
  }
};

}  // namespace

SubjectReader Bank::open_subject(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  auto r = std::make_unique<SubjectReader::Impl>();
  r->bank = impl_->bank;
  r->object = subject_path(id);
  ReaderOpening<SubjectReader::Impl> opening{b, *r, group.get()};
  opening.read_header();
  opening.bound_the_tuples();
  opening.open_streams();
  opening.open_scan_attributes();
  opening.check_streams_stored();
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
      if (t.mapped() && std::abs(t.d) > r.max_abs_offset)
        r.corrupt("skin/uvd", row + i,
                  "offset d = " + std::to_string(t.d) + " is beyond the max_offset it was mapped with");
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
  r.unmapped_vertex_rows.read(r.unmapped_vertex.get(), r.unmapped_count, first, vertex_index.size(), 1,
                              vertex_index.data(), r.at("unmapped/vertex"));
  r.unmapped_position_rows.read(r.unmapped_position.get(), r.unmapped_count, first, position.size(), 3,
                                floats(position), r.at("unmapped/position"));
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
  if (const std::string problem = correction_problem(c, r.info.vertex_count, r.unmapped_count,
                                                     r.domain_triangles, rows == CorrectionRows::Deferred);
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
                     std::to_string(first + covered.size()) + ") are outside its " +
                     std::to_string(r.unmapped_count) + " unmapped rows");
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
  const std::vector<std::uint32_t> tri =
      read_whole<std::uint32_t, std::uint32_t>(h, "triangle", 1, at("triangle"));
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

const AttributeLayout& SubjectReader::attributes() const { return impl_->layout; }

AttributeLayout Bank::attributes(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  const std::string object = subject_path(id);
  return attribute_layout(group.get(), object, read_info(group.get(), b.at(object)).texture_file, b);
}

void SubjectReader::read_attributes(std::uint64_t first, std::size_t count, VertexAttributes& out) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  r.check_range("attributes", first, count, r.info.vertex_count);
  out.clear();
  const AttributeLayout& l = r.layout;
  const std::size_t channels = std::size_t(l.colour_channels);
  if (l.colour == ColourType::UInt8) {
    out.colour_u8.resize(count * channels);
    read_rows<std::uint8_t>(r.colour.get(), first, count, int(channels), out.colour_u8.data(),
                            r.at("attributes/colour"));
  }
  if (l.colour == ColourType::Float32) {
    out.colour_f32.resize(count * channels);
    read_rows<float>(r.colour.get(), first, count, int(channels), out.colour_f32.data(),
                     r.at("attributes/colour"));
  }
  if (l.normals) {
    out.normals.resize(count);
    read_rows<float>(r.normal.get(), first, count, 3, floats(std::span<Vec3f>(out.normals)),
                     r.at("attributes/normal"));
  }
  if (l.texcoords == TexCoordKind::PerVertex) {
    out.texcoords.resize(count);
    read_rows<float>(r.texcoord.get(), first, count, 2, count ? out.texcoords.front().data() : nullptr,
                     r.at("attributes/texcoord"));
  }
}

void SubjectReader::read_corner_texcoords(std::uint64_t first, std::span<CornerTexCoords> out) {
  silence_hdf5_errors();
  Impl& r = *impl_;
  if (r.layout.texcoords != TexCoordKind::PerCorner)
    throw StoreError(r.bank->name + ": subject '" + r.info.id + "' has no corner texture coordinates");
  r.check_range("corner texture coordinates", first, out.size(), r.info.triangle_count);
  if (out.empty()) return;
  read_rows<float>(r.corner_texcoord.get(), first, out.size(), 6, out.front().data(),
                   r.at("attributes/corner_texcoord"));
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

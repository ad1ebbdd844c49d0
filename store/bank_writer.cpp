// SubjectWriter (store/bank.h): a subject streamed into an anonymous group, committed under its id
// (replacing one of that id) by one durable flush.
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

#include "store/detail/bank_rows.h"

namespace skinbank::store {

using namespace detail;

namespace {

void write_landmarks(hid_t subject, const LandmarkRecord& l, const Where& where) {
  GroupHandle group = create_group(subject, "landmarks", where);
  write_string_dataset(group.get(), "names", l.names, where);
  write_whole<float>(group.get(), "positions", floats(l.positions), l.positions.size(), 3, where);
  if (!l.image_points.empty()) {
    write_whole<float>(group.get(), "image_points", floats(l.image_points), l.image_points.size(), 3, where);
    write_whole<std::uint8_t>(group.get(), "image_hit", l.image_hit.data(), l.image_hit.size(), 1, where);
  }
}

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

void write_correction_group(hid_t parent, const std::string& object, const CorrectionRecord& c,
                            std::uint64_t unmapped, const OpenBank& b) {
  const auto at = [&](const char* name) { return b.at(object + "/" + name); };
  GroupHandle g = create_group(parent, "correction", b.at(object));
  const hid_t h = g.get();
  write_scalar_attribute<std::uint32_t>(h, "neighbours", c.neighbours, b.at(object));
  if (c.unmapped_rows) {
    // Made chunk by chunk, checked and written as they come.
    DatasetHandle covered =
        create_dataset<std::uint8_t>(h, "unmapped_covered", unmapped, 1, false, at("unmapped_covered"));
    DatasetHandle cluster =
        create_dataset<std::uint32_t>(h, "unmapped_cluster", unmapped, 1, false, at("unmapped_cluster"));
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
  // The scan's attributes (attributes/*), those of `layout` only.
  AttributeLayout layout;
  RowAppender<std::uint8_t> colour_u8;
  RowAppender<float> colour_f32, normal, texcoord, corner_texcoord;
  std::uint64_t attribute_rows = 0;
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
  bool has_vertex_attributes() const {
    return layout.colour != ColourType::None || layout.normals || layout.texcoords == TexCoordKind::PerVertex;
  }
  //! As finish_skin, for the per-vertex attributes.
  void finish_attributes() {
    colour_u8.finish();
    colour_f32.finish();
    normal.finish();
    texcoord.finish();
  }
  void close_datasets() {
    colour_u8.close();
    colour_f32.close();
    normal.close();
    texcoord.close();
    corner_texcoord.close();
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

void SubjectWriter::append_attributes(const VertexAttributes& a) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  const AttributeLayout& l = w.layout;
  const std::size_t channels = std::size_t(l.colour_channels);
  std::size_t n = 0;
  if (l.colour == ColourType::UInt8)
    n = a.colour_u8.size() / channels;
  else if (l.colour == ColourType::Float32)
    n = a.colour_f32.size() / channels;
  else if (l.normals)
    n = a.normals.size();
  else
    n = a.texcoords.size();
  if (!w.has_vertex_attributes() ||
      a.colour_u8.size() != (l.colour == ColourType::UInt8 ? n * channels : 0) ||
      a.colour_f32.size() != (l.colour == ColourType::Float32 ? n * channels : 0) ||
      a.normals.size() != (l.normals ? n : 0) ||
      a.texcoords.size() != (l.texcoords == TexCoordKind::PerVertex ? n : 0))
    throw InvalidInput(w.subject() + ": attribute rows do not match the subject's attributes (" +
                       std::to_string(n) + " vertices of " + std::to_string(a.colour_u8.size()) + "+" +
                       std::to_string(a.colour_f32.size()) + " colour values, " +
                       std::to_string(a.normals.size()) + " normals, " + std::to_string(a.texcoords.size()) +
                       " texture coordinates)");
  if (n > w.info.vertex_count - w.attribute_rows)
    throw InvalidInput(w.subject() + ": append_attributes would bring the attribute rows to " +
                       std::to_string(w.attribute_rows + n) + ", more than vertex_count " +
                       std::to_string(w.info.vertex_count));
  try {
    w.colour_u8.append(a.colour_u8.data(), l.colour == ColourType::UInt8 ? n : 0);
    w.colour_f32.append(a.colour_f32.data(), l.colour == ColourType::Float32 ? n : 0);
    if (l.normals && n > 0) w.normal.append(floats(a.normals), n);
    if (l.texcoords == TexCoordKind::PerVertex && n > 0) w.texcoord.append(a.texcoords.front().data(), n);
  } catch (...) {
    w.failed = true;
    w.bank->seal();
    throw;
  }
  w.attribute_rows += n;
}

void SubjectWriter::append_faces(std::span<const Tri> faces, std::span<const CornerTexCoords> texcoords) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  w.require_open();
  check_indices(faces, w.info.vertex_count, w.subject(), w.face_rows);
  const bool corners = w.layout.texcoords == TexCoordKind::PerCorner;
  if (texcoords.size() != (corners ? faces.size() : 0))
    throw InvalidInput(w.subject() + ": " + std::to_string(texcoords.size()) +
                       " corner texture coordinates for " + std::to_string(faces.size()) + " faces" +
                       (corners ? "" : " of a subject stored without them"));
  try {
    // With every skin tuple appended, the skin's last partial chunks are written now and their row
    // buffers (2 MiB) freed, rather than held through the faces until commit.
    if (w.tuples == w.info.vertex_count) w.finish_skin();
    if (w.attribute_rows == w.info.vertex_count) w.finish_attributes();
    w.faces.append(indices(faces), faces.size());
    if (corners && !texcoords.empty()) w.corner_texcoord.append(texcoords.front().data(), texcoords.size());
  } catch (...) {
    w.failed = true;
    w.bank->seal();
    throw;
  }
  w.face_rows += faces.size();
}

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
    write_whole<float>(h, "vertices", floats(t.simplified.vertices), t.simplified.vertices.size(), 3,
                       at("vertices"));
    write_whole<std::uint32_t>(h, "faces", indices(t.simplified.faces), t.simplified.faces.size(), 3,
                               at("faces"));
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
  if (w.has_vertex_attributes() && w.attribute_rows != w.tuples)
    mismatch("the vertex count of the attribute rows", w.tuples, w.attribute_rows);
  if (final_info.texture_file != w.info.texture_file)
    throw StoreError(w.subject() + ": commit with a different texture_file");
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
    w.finish_attributes();
    w.faces.finish();
    w.corner_texcoord.finish();
    write_info(w.group.get(), final_info, b.at(w.object));
    // Last of the subject's attributes: the checksum over all the others (attribute_checksum.h).
    write_string_attribute(w.group.get(), kAttributesChecksum,
                           attributes_checksum(w.group.get(), b.at(w.object)), b.at(w.object));
    w.close_datasets();
    // 1. Everything of the new subject on disk, still linked nowhere: a crash in this flush leaves
    //    unreferenced space, never a damaged link.
    b.flush_durable(w.object);

    // 2. Linking, in the metadata cache only until step 3. A link is never overwritten, so an old
    //    subject is first moved aside (not deleted: if linking the new one fails it is moved back).
    const bool had_old = link_exists(file, target, b.at(target));
    if (had_old && !w.replace)
      throw StoreError("subject '" + w.info.id + "' already exists in " + b.name + " (use `replace`)");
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

namespace {

//! What begin_subject refuses before it writes anything: an invalid id, a read-only bank, a subject
//! that exists (unless replaced), more vertices than uint32 indexes, a base model or attribute layout
//! or landmarks that do not hold together.
void check_subject_header(const OpenBank& b, const SubjectHeader& header, bool replace) {
  const SubjectInfo& info = header.info;
  require_valid_id(info.id, b.name);
  if (b.mode != OpenMode::ReadWrite)
    throw StoreError("bank " + b.name + " is open read-only; cannot add subject '" + info.id + "'");
  if (!replace && link_exists(b.file.get(), subject_path(info.id), b.at(subject_path(info.id))))
    throw StoreError("subject '" + info.id + "' already exists in " + b.name + " (use `replace`)");
  // Scan vertex indices are uint32 in faces and unmapped/vertex (0xffffffff is reserved).
  if (info.vertex_count >= SkinTuple::kUnmapped)
    throw InvalidInput("subject '" + info.id + "' has " + std::to_string(info.vertex_count) +
                       " vertices; the bank indexes scan vertices with uint32 (at most 4294967294)");
  check_finite(header.base_vertices, "base model of subject '" + info.id + "'");
  const AttributeLayout& layout = header.attributes;
  if ((layout.colour == ColourType::None) != (layout.colour_channels == 0) ||
      (layout.colour != ColourType::None && layout.colour_channels != 3 && layout.colour_channels != 4))
    throw InvalidInput("attributes of subject '" + info.id + "': colours have 3 or 4 channels, not " +
                       std::to_string(layout.colour_channels));
  if (!layout.texture.empty() && layout.texcoords == TexCoordKind::None)
    throw InvalidInput("attributes of subject '" + info.id + "': a texture without texture coordinates");
  if (layout.texture != info.texture_file)
    throw InvalidInput("attributes of subject '" + info.id + "': texture '" + layout.texture +
                       "' differs from info.texture_file '" + info.texture_file + "'");
  check_indices(header.base_faces, header.base_vertices.size(), "base model of subject '" + info.id + "'");
  if (const std::string problem = landmark_problem(header.landmarks); !problem.empty())
    throw InvalidInput("landmarks of subject '" + info.id + "': " + problem);
}

}  // namespace

namespace {

//! The steps of Bank::begin_subject over the writer being made, in the anonymous group it stages the
//! subject in: the whole parts first, then a row appender per streamed dataset. (A template only
//! because the writer's Impl is private to SubjectWriter and its friend Bank.)
template <class Writer>
struct WriterOpening {
  const OpenBank& b;
  Writer& s;
  hid_t g;
  std::shared_ptr<EncodeBuffers> buffers = std::make_shared<EncodeBuffers>();

  Where at(const char* name) const { return b.at(s.object + "/" + name); }

  template <class T>
  RowAppender<T> stream(const char* path, int cols) const {
    return RowAppender<T>(create_dataset<T>(g, path, 0, cols, true, at(path)), cols, at(path), buffers);
  }

  //! The base model and the landmarks, written whole.
  void write_whole_parts(const SubjectHeader& header) const {
    GroupHandle base = create_group(g, "base", at("base"));
    write_whole<float>(base.get(), "vertices", floats(header.base_vertices), header.base_vertices.size(), 3,
                       at("base/vertices"));
    write_whole<std::uint32_t>(base.get(), "faces", indices(header.base_faces), header.base_faces.size(), 3,
                               at("base/faces"));
    base.reset();
    if (!header.landmarks.names.empty()) write_landmarks(g, header.landmarks, at("landmarks"));
  }

  //! The skin, the unmapped vertices and the faces, empty and growing by rows.
  void open_streams() {
    create_group(g, "skin", at("skin"));
    create_group(g, "unmapped", at("unmapped"));
    s.triangle = stream<std::uint32_t>("skin/triangle", 1);
    s.uvd = stream<float>("skin/uvd", 3);
    s.mapped = stream<std::uint8_t>("skin/mapped", 1);
    s.unmapped_vertex = stream<std::uint32_t>("unmapped/vertex", 1);
    s.unmapped_position = stream<float>("unmapped/position", 3);
    s.faces = stream<std::uint32_t>("faces", 3);
  }

  //! A stream per scan attribute the layout has.
  void open_attribute_streams(const AttributeLayout& layout) {
    if (!layout.any()) return;
    create_group(g, "attributes", at("attributes"));
    if (layout.colour == ColourType::UInt8)
      s.colour_u8 = stream<std::uint8_t>("attributes/colour", layout.colour_channels);
    if (layout.colour == ColourType::Float32)
      s.colour_f32 = stream<float>("attributes/colour", layout.colour_channels);
    if (layout.normals) s.normal = stream<float>("attributes/normal", 3);
    if (layout.texcoords == TexCoordKind::PerVertex) s.texcoord = stream<float>("attributes/texcoord", 2);
    if (layout.texcoords == TexCoordKind::PerCorner)
      s.corner_texcoord = stream<float>("attributes/corner_texcoord", 6);
  }
};

}  // namespace

SubjectWriter Bank::begin_subject(const SubjectHeader& header, bool replace) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  check_subject_header(b, header, replace);
  const SubjectInfo& info = header.info;

  auto w = std::make_unique<SubjectWriter::Impl>();
  w->bank = impl_->bank;
  w->info = info;
  w->replace = replace;
  w->layout = header.attributes;
  w->object = subject_path(info.id);
  w->aside = "/staging/" + info.id + "." + std::to_string(::getpid()) + ".old";
  if (!b.writing.insert(info.id).second)
    throw StoreError("subject '" + info.id + "' is already being written to " + b.name + " by this process");
  w->registered = true;
  SubjectWriter writer(std::move(w));  // from here on, a failure drops the anonymous group
  SubjectWriter::Impl& s = *writer.impl_;
  s.group = create_group(b.file.get(), std::nullopt, b.at(s.object));
  try {
    WriterOpening<SubjectWriter::Impl> opening{b, s, s.group.get()};
    opening.write_whole_parts(header);
    opening.open_streams();
    opening.open_attribute_streams(header.attributes);
  } catch (...) {
    b.seal();  // a failed write (see OpenBank::seal)
    throw;
  }
  return writer;
}

}  // namespace skinbank::store

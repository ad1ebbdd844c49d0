#include "stream/mesh_reader.h"

#include <algorithm>
#include <cctype>

#include "stream/detail/readers.h"

namespace skinbank::stream {

MeshFormat format_from_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".stl") return MeshFormat::Stl;
  throw InvalidInput(path.string() + ": unknown mesh file extension '" + ext +
                     "' (expected .ply, .obj or .stl)");
}

std::unique_ptr<MeshReader> MeshReader::open(const std::filesystem::path& path,
                                             const ReaderOptions& options) {
  switch (format_from_extension(path)) {
    case MeshFormat::Ply:
      return detail::open_ply(path, options);
    case MeshFormat::Obj:
      return detail::open_obj(path, options);
    case MeshFormat::Stl:
      return detail::open_stl(path, options);
  }
  throw InvalidInput(path.string() + ": unknown mesh format");
}

std::string ignored_attributes_message(const MeshInfo& info, AttributeUse use) {
  const std::vector<std::string>& dropped = use == AttributeUse::Kept ? info.unreadable : info.ignored;
  if (dropped.empty()) return {};
  std::string m = info.path.string() + ": not kept: ";
  for (std::size_t i = 0; i < dropped.size(); ++i) m += (i ? "; " : "") + dropped[i];
  return m;
}

std::string describe(const AttributeLayout& a) {
  std::vector<std::string> parts;
  if (a.colour != ColourType::None)
    parts.push_back(std::string("vertex colours (") + (a.colour == ColourType::UInt8 ? "8-bit " : "float ") +
                    (a.colour_channels == 4 ? "RGBA)" : "RGB)"));
  if (a.normals) parts.push_back("normals");
  if (a.texcoords == TexCoordKind::PerVertex) parts.push_back("texture coordinates per vertex");
  if (a.texcoords == TexCoordKind::PerCorner) parts.push_back("texture coordinates per corner");
  if (!a.texture.empty()) parts.push_back("texture " + a.texture);
  if (parts.empty()) return "none";
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? ", " : "") + parts[i];
  return out;
}

Mesh read_mesh(const std::filesystem::path& path, const ReaderOptions& options) {
  auto reader = MeshReader::open(path, options);
  Mesh mesh;
  // The count was checked against the file size when the header was parsed, so this is bounded by
  // the file, not by what the header claims.
  mesh.vertices.resize(reader->info().vertex_count);
  std::size_t got = 0;
  while (got < mesh.vertices.size()) {
    const std::size_t n = reader->read_vertices(std::span<Vec3f>(mesh.vertices).subspan(got));
    if (n == 0) break;
    got += n;
  }
  if (got != mesh.vertices.size())
    throw FormatError(path.string(), "fewer vertices than the header declares");
  while (reader->read_triangles(mesh.faces, 1 << 16) > 0) {
  }
  return mesh;
}

}  // namespace skinbank::stream

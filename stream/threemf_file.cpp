#include "stream/threemf_file.h"

#include <Model/COM/NMR_DLLInterfaces.h>

#include <cmath>
#include <system_error>

#include "stream/partial_files.h"

namespace skinbank::stream {
namespace {

// One lib3mf object reference, released when it goes out of scope.
class Handle {
 public:
  Handle() = default;
  ~Handle() {
    if (p_) NMR::lib3mf_release(p_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  NMR::PLib3MFBase* get() const { return p_; }
  NMR::PLib3MFBase** out() { return &p_; }

 private:
  NMR::PLib3MFBase* p_ = nullptr;
};

// Throws FormatError naming the file, with lib3mf's message of what failed on `instance`.
void check(LIB3MFRESULT result, const Handle& instance, const std::filesystem::path& path, const char* what) {
  if (result == LIB3MF_OK) return;
  std::string message = what;
  DWORD code = 0;
  LPCSTR text = nullptr;
  if (instance.get() && NMR::lib3mf_getlasterror(instance.get(), &code, &text) == LIB3MF_OK && text && *text)
    message += std::string(": ") + text;
  throw FormatError(path.string(), "3MF: " + message);
}

const char* unit_name(DWORD unit) {
  switch (unit) {
    case NMR::MODELUNIT_MICROMETER:
      return "micron";
    case NMR::MODELUNIT_MILLIMETER:
      return "millimeter";
    case NMR::MODELUNIT_CENTIMETER:
      return "centimeter";
    case NMR::MODELUNIT_INCH:
      return "inch";
    case NMR::MODELUNIT_FOOT:
      return "foot";
    case NMR::MODELUNIT_METER:
      return "meter";
    default:
      return "unknown";
  }
}

// The model written to `partial`: lib3mf builds the whole package in memory and writes it at once.
void write_model(const std::filesystem::path& path, const std::filesystem::path& partial,
                 std::span<const Vec3f> vertices, std::span<const Tri> faces, std::span<const Rgb8> colours,
                 const std::string& name) {
  Handle model;
  if (NMR::lib3mf_createmodel(model.out()) != LIB3MF_OK) throw FormatError(path.string(), "3MF: no model");
  check(NMR::lib3mf_model_setunit(model.get(), NMR::MODELUNIT_MILLIMETER), model, path, "unit");
  Handle mesh;
  check(NMR::lib3mf_model_addmeshobject(model.get(), mesh.out()), model, path, "mesh object");
  if (!name.empty()) check(NMR::lib3mf_object_setnameutf8(mesh.get(), name.c_str()), mesh, path, "name");
  std::vector<NMR::MODELMESHVERTEX> v(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) v[i] = {{vertices[i].x, vertices[i].y, vertices[i].z}};
  std::vector<NMR::MODELMESHTRIANGLE> t(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f) t[f] = {{faces[f][0], faces[f][1], faces[f][2]}};
  check(NMR::lib3mf_meshobject_setgeometry(mesh.get(), v.data(), DWORD(v.size()), t.data(), DWORD(t.size())),
        mesh, path, "geometry");
  std::vector<NMR::MODELMESHVERTEX>().swap(v);
  if (!colours.empty()) {
    Handle properties;
    check(NMR::lib3mf_meshobject_createpropertyhandler(mesh.get(), properties.out()), mesh, path,
          "property handler");
    std::vector<NMR::MODELMESH_TRIANGLECOLOR_SRGB> c(faces.size());
    for (std::size_t f = 0; f < faces.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Rgb8& rgb = colours[faces[f][k]];
        c[f].m_Colors[k] = {rgb[0], rgb[1], rgb[2], 255};  // alpha 0 would mean "no colour"
      }
    check(NMR::lib3mf_propertyhandler_setgradientcolorarray(properties.get(), c.data()), properties, path,
          "colours");
    // The format asks an object with triangle properties for a default one: the mean colour.
    double mean[3] = {0, 0, 0};
    for (const Rgb8& rgb : colours)
      for (int k = 0; k < 3; ++k) mean[k] += rgb[k];
    const auto channel = [&](int k) { return BYTE(std::lround(mean[k] / double(colours.size()))); };
    Handle fallback;
    check(NMR::lib3mf_object_createdefaultpropertyhandler(mesh.get(), fallback.out()), mesh, path,
          "default property");
    check(NMR::lib3mf_defaultpropertyhandler_setcolorrgb(fallback.get(), channel(0), channel(1), channel(2)),
          fallback, path, "default colour");
  }
  Handle item;
  check(NMR::lib3mf_model_addbuilditem(model.get(), mesh.get(), nullptr, item.out()), model, path,
        "build item");
  Handle writer;
  check(NMR::lib3mf_model_querywriter(model.get(), "3mf", writer.out()), model, path, "writer");
  check(NMR::lib3mf_writer_writetofileutf8(writer.get(), partial.c_str()), writer, path, "write");
}

}  // namespace

void write_3mf(const std::filesystem::path& path, std::span<const Vec3f> vertices, std::span<const Tri> faces,
               std::span<const Rgb8> colours, const std::string& name) {
  if (!colours.empty() && colours.size() != vertices.size())
    throw InvalidInput(path.string() + ": " + std::to_string(colours.size()) + " colours for " +
                       std::to_string(vertices.size()) + " vertices");
  if (vertices.size() >= (1ull << 32) || faces.size() >= (1ull << 32))
    throw InvalidInput(path.string() + ": too many vertices or triangles for 3MF");
  for (const Tri& t : faces)
    for (std::uint32_t i : t)
      if (i >= vertices.size()) throw InvalidInput(path.string() + ": a face index is out of range");
  const std::filesystem::path partial(path.string() + ".partial");
  {
    const PartialFile registered(partial);
    try {
      write_model(path, partial, vertices, faces, colours, name);
    } catch (...) {
      std::error_code ec;
      std::filesystem::remove(partial, ec);
      throw;
    }
    std::filesystem::rename(partial, path);
  }
}

ThreeMfContents read_3mf(const std::filesystem::path& path) {
  ThreeMfContents out;
  Handle model;
  if (NMR::lib3mf_createmodel(model.out()) != LIB3MF_OK) throw FormatError(path.string(), "3MF: no model");
  Handle reader;
  check(NMR::lib3mf_model_queryreader(model.get(), "3mf", reader.out()), model, path, "reader");
  check(NMR::lib3mf_reader_readfromfileutf8(reader.get(), path.c_str()), reader, path, "read");
  DWORD unit = 0;
  check(NMR::lib3mf_model_getunit(model.get(), &unit), model, path, "unit");
  out.unit = unit_name(unit);
  Handle objects;
  check(NMR::lib3mf_model_getmeshobjects(model.get(), objects.out()), model, path, "mesh objects");
  out.manifold_and_oriented = true;
  while (true) {
    BOOL more = false;
    check(NMR::lib3mf_resourceiterator_movenext(objects.get(), &more), objects, path, "mesh objects");
    if (!more) break;
    Handle mesh;
    check(NMR::lib3mf_resourceiterator_getcurrent(objects.get(), mesh.out()), objects, path, "mesh object");
    ++out.objects;
    DWORD nv = 0, nt = 0;
    check(NMR::lib3mf_meshobject_getvertexcount(mesh.get(), &nv), mesh, path, "vertex count");
    check(NMR::lib3mf_meshobject_gettrianglecount(mesh.get(), &nt), mesh, path, "triangle count");
    std::vector<NMR::MODELMESHVERTEX> v(nv);
    std::vector<NMR::MODELMESHTRIANGLE> t(nt);
    DWORD got = 0;
    if (nv) check(NMR::lib3mf_meshobject_getvertices(mesh.get(), v.data(), nv, &got), mesh, path, "vertices");
    if (nt)
      check(NMR::lib3mf_meshobject_gettriangleindices(mesh.get(), t.data(), nt, &got), mesh, path,
            "triangles");
    BOOL manifold = false;
    check(NMR::lib3mf_meshobject_ismanifoldandoriented(mesh.get(), &manifold), mesh, path, "manifold");
    out.manifold_and_oriented = out.manifold_and_oriented && manifold;
    const std::uint32_t base = std::uint32_t(out.mesh.vertices.size());
    for (const auto& p : v)
      out.mesh.vertices.push_back({p.m_fPosition[0], p.m_fPosition[1], p.m_fPosition[2]});
    for (const auto& f : t)
      out.mesh.faces.push_back({base + f.m_nIndices[0], base + f.m_nIndices[1], base + f.m_nIndices[2]});
    Handle properties;
    check(NMR::lib3mf_meshobject_createpropertyhandler(mesh.get(), properties.out()), mesh, path,
          "property handler");
    for (DWORD f = 0; f < nt; ++f) {
      NMR::eModelPropertyType type = NMR::MODELPROPERTYTYPE_NONE;
      check(NMR::lib3mf_propertyhandler_getpropertytype(properties.get(), f, &type), properties, path,
            "property type");
      if (type != NMR::MODELPROPERTYTYPE_COLOR) continue;
      NMR::MODELMESH_TRIANGLECOLOR_SRGB c;
      check(NMR::lib3mf_propertyhandler_getcolor(properties.get(), f, &c), properties, path, "colour");
      std::array<Rgb8, 3> corners;
      for (int k = 0; k < 3; ++k)
        corners[k] = {c.m_Colors[k].m_Red, c.m_Colors[k].m_Green, c.m_Colors[k].m_Blue};
      out.corner_colours.push_back(corners);
    }
  }
  return out;
}

std::string lib3mf_version() {
  DWORD major = 0, minor = 0, micro = 0;
  NMR::lib3mf_getinterfaceversion(&major, &minor, &micro);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(micro);
}

}  // namespace skinbank::stream

#include "store/detail/attributes.h"

#include <xxhash.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

namespace skinbank::store::detail {
namespace {

struct Hasher {
  XXH3_state_t* state = XXH3_createState();
  Hasher() {
    if (!state) throw std::bad_alloc();
    XXH3_64bits_reset(state);
  }
  ~Hasher() { XXH3_freeState(state); }
  Hasher(const Hasher&) = delete;
  Hasher& operator=(const Hasher&) = delete;
  void bytes(const void* p, std::size_t n) { XXH3_64bits_update(state, p, n); }
  void u64(std::uint64_t v) {
    unsigned char b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));
    bytes(b, 8);
  }
  void text(const std::string& s) {
    u64(s.size());
    bytes(s.data(), s.size());
  }
};

herr_t collect_name(hid_t, const char* name, const H5A_info_t*, void* out) {
  static_cast<std::vector<std::string>*>(out)->emplace_back(name);
  return 0;
}

//! The value of a string attribute (any element count), element by element, padding removed.
std::vector<std::string> string_values(hid_t object, hid_t attr, hid_t type, const char* name, hssize_t count,
                                       const Where& where) {
  std::vector<std::string> values;
  const std::string what = std::string("read attribute '") + name + "' of";
  if (check_tri(H5Tis_variable_str(type), where, what.c_str()) > 0) {
    if (count == 1) check_vlen_attribute(object, name, where);
    TypeHandle memory(H5Tcopy(H5T_C_S1), where, what.c_str());
    check(H5Tset_size(memory.get(), H5T_VARIABLE), where, what.c_str());
    check(H5Tset_cset(memory.get(), H5Tget_cset(type)), where, what.c_str());
    std::vector<char*> text(std::size_t(count), nullptr);
    check(H5Aread(attr, memory.get(), text.data()), where, what.c_str());
    for (char* t : text) {
      values.emplace_back(t ? t : "");
      H5free_memory(t);
    }
    return values;
  }
  const std::size_t size = H5Tget_size(type);
  std::vector<char> raw(size * std::size_t(count) + 1, '\0');
  check(H5Aread(attr, type, raw.data()), where, what.c_str());
  for (hssize_t i = 0; i < count; ++i) {
    std::string v(raw.data() + std::size_t(i) * size, size);
    v.resize(std::strlen(v.c_str()));  // NUL padding or termination
    if (H5Tget_strpad(type) == H5T_STR_SPACEPAD) v.erase(v.find_last_not_of(' ') + 1);
    values.push_back(std::move(v));
  }
  return values;
}

}  // namespace

void write_string_attribute(hid_t obj, const char* name, const std::string& value, const Where& where) {
  const std::string what = std::string("write attribute '") + name + "' of";
  if (value.find('\0') != std::string::npos)
    throw InvalidInput(where.file + ": attribute '" + std::string(name) + "' of " + where.object +
                       ": a string with a NUL byte cannot be stored");
  const std::size_t size = std::max<std::size_t>(1, value.size());
  TypeHandle type(H5Tcopy(H5T_C_S1), where, what.c_str());
  check(H5Tset_size(type.get(), size), where, what.c_str());
  check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), where, what.c_str());
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), where, what.c_str());
  DataspaceHandle space(H5Screate(H5S_SCALAR), where, "create a dataspace for");
  if (check_tri(H5Aexists(obj, name), where, what.c_str()) > 0)
    check(H5Adelete(obj, name), where, what.c_str());
  AttributeHandle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), where,
                       what.c_str());
  std::string padded = value;
  padded.resize(size, '\0');
  check(H5Awrite(attr.get(), type.get(), padded.data()), where, what.c_str());
}

std::string read_string_attribute(hid_t obj, const char* name, const Where& where) {
  const std::string what = std::string("read attribute '") + name + "' of";
  if (check_tri(H5Aexists(obj, name), where, what.c_str()) == 0)
    throw StoreError(where.file + ": " + where.object + " has no attribute '" + name +
                     "' (not a skinbank bank, or damaged)");
  AttributeHandle attr(H5Aopen(obj, name, H5P_DEFAULT), where, what.c_str());
  TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
  DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
  if (H5Tget_class(type.get()) != H5T_STRING || H5Sget_simple_extent_npoints(space.get()) != 1)
    throw StoreError(where.file + ": attribute '" + name + "' of " + where.object +
                     " is not a single string");
  return string_values(obj, attr.get(), type.get(), name, 1, where).front();
}

std::optional<std::string> read_string_attribute_if_present(hid_t obj, const char* name, const Where& where) {
  const std::string what = std::string("read attribute '") + name + "' of";
  // Opened without asking first whether it exists: the name is looked up once, not twice.
  const hid_t id = H5Aopen(obj, name, H5P_DEFAULT);
  if (id < 0) {
    H5Eclear2(H5E_DEFAULT);
    return std::nullopt;
  }
  AttributeHandle attr(id, where, what.c_str());
  TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
  DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
  if (H5Tget_class(type.get()) != H5T_STRING || H5Sget_simple_extent_npoints(space.get()) != 1)
    throw StoreError(where.file + ": attribute '" + name + "' of " + where.object +
                     " is not a single string");
  return string_values(obj, attr.get(), type.get(), name, 1, where).front();
}

std::string attributes_checksum(hid_t object, const Where& where) {
  std::vector<std::string> names;
  hsize_t index = 0;
  check(H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_INC, &index, collect_name, &names), where,
        "list the attributes of");
  std::sort(names.begin(), names.end());
  Hasher h;
  for (const std::string& name : names) {
    if (name == kAttributesChecksum) continue;
    const std::string what = "read attribute '" + name + "' of";
    AttributeHandle attr(H5Aopen(object, name.c_str(), H5P_DEFAULT), where, what.c_str());
    TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
    DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
    const hssize_t count = H5Sget_simple_extent_npoints(space.get());
    if (count < 0) fail(where, what);
    const H5T_class_t klass = H5Tget_class(type.get());
    h.text(name);
    h.u64(std::uint64_t(klass));
    h.u64(std::uint64_t(count));
    if (klass == H5T_STRING) {
      for (const std::string& v : string_values(object, attr.get(), type.get(), name.c_str(), count, where))
        h.text(v);
      continue;
    }
    // Numbers (and anything else) in the machine's native form of the stored type.
    TypeHandle native(H5Tget_native_type(type.get(), H5T_DIR_ASCEND), where, what.c_str());
    const std::size_t size = H5Tget_size(native.get());
    if (klass == H5T_INTEGER) h.u64(std::uint64_t(H5Tget_sign(type.get())));
    h.u64(size);
    std::vector<unsigned char> raw(size * std::size_t(count));
    check(H5Aread(attr.get(), native.get(), raw.data()), where, what.c_str());
    h.bytes(raw.data(), raw.size());
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(XXH3_64bits_digest(h.state)));
  return std::string("xxh3-64:") + hex;
}

}  // namespace skinbank::store::detail

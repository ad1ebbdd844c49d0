#include "store/detail/hdf5_handles.h"

#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <vector>

namespace skinbank::store::detail {

void silence_hdf5_errors() {
  // The automatic handler prints the whole HDF5 stack to stderr; we report one sentence instead.
  // HDF5's atexit handler closes files still open at exit; skinbank closes every file itself and
  // deliberately leaves a sealed one (a failed write, bank.cpp) unclosed, which HDF5 1.10's handler
  // would crash on. Only effective before the library's first use (a no-op afterwards).
  static const bool no_atexit = [] {
    H5dont_atexit();
    return true;
  }();
  (void)no_atexit;
  thread_local bool silenced = false;
  if (!silenced) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    silenced = true;
  }
}

namespace {

struct StackText {
  std::vector<std::string> descriptions;  // outermost (API call) first
};

herr_t collect(unsigned, const H5E_error2_t* err, void* data) {
  auto* text = static_cast<StackText*>(data);
  if (err->desc && *err->desc) text->descriptions.emplace_back(err->desc);
  return 0;
}

bool mentions_checksum(const std::string& s) {
  std::string lower(s);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  return lower.find("checksum") != std::string::npos || lower.find("fletcher32") != std::string::npos;
}

//! HDF5's innermost description, folded to one short clause: its I/O failures read "file write
//! failed: time = <date>\n, filename = ..., errno = 28, error message = 'No space left on device',
//! buf = ..."; only the operation and the system's message are kept ("file write failed: No space
//! left on device").
std::string folded(const std::string& description) {
  const std::string marker = "error message = '";
  const std::size_t at = description.find(marker);
  std::string lead = description.substr(0, description.find(": time ="));
  if (at == std::string::npos) {
    std::replace(lead.begin(), lead.end(), '\n', ' ');
    return lead;
  }
  const std::size_t start = at + marker.size(), end = description.find('\'', start);
  return lead + ": " + description.substr(start, end == std::string::npos ? std::string::npos : end - start);
}

}  // namespace

StoreError checksum_mismatch(const Where& where) {
  return StoreError("checksum mismatch in " +
                    (where.object.empty() ? std::string("the file") : where.object) + " (" + where.file +
                    "): the stored data is corrupt");
}

void fail(const Where& where, const std::string& what) {
  StackText text;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect, &text);
  H5Eclear2(H5E_DEFAULT);

  const std::string object = where.object.empty() ? std::string() : " " + where.object;
  if (std::any_of(text.descriptions.begin(), text.descriptions.end(), mentions_checksum))
    throw checksum_mismatch(where);
  std::string message = where.file + ": cannot " + what + object;
  if (!text.descriptions.empty()) message += ": " + folded(text.descriptions.back());
  throw StoreError(message);
}

TypeHandle utf8_string_type(const Where& where) {
  TypeHandle type(H5Tcopy(H5T_C_S1), where, "create a string type for");
  check(H5Tset_size(type.get(), H5T_VARIABLE), where, "create a string type for");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), where, "create a string type for");
  return type;
}

namespace {
void* capped_alloc(std::size_t size, void* info) {
  return size > *static_cast<const std::size_t*>(info) ? nullptr : std::malloc(size);
}
void capped_free(void* p, void*) { std::free(p); }
}  // namespace

PlistHandle capped_vlen_transfer(std::size_t max_bytes, const Where& where) {
  // HDF5 keeps the info pointer, not the value: one cap per distinct value, alive for the process.
  static thread_local std::vector<std::unique_ptr<std::size_t>> caps;
  auto it = std::find_if(caps.begin(), caps.end(), [&](const auto& c) { return *c == max_bytes; });
  if (it == caps.end()) {
    caps.push_back(std::make_unique<std::size_t>(max_bytes));
    it = caps.end() - 1;
  }
  PlistHandle dxpl(H5Pcreate(H5P_DATASET_XFER), where, "prepare to read");
  check(H5Pset_vlen_mem_manager(dxpl.get(), capped_alloc, it->get(), capped_free, nullptr), where,
        "prepare to read");
  return dxpl;
}

namespace {

std::uint64_t little_endian(const std::uint8_t* p, std::size_t bytes) {
  std::uint64_t v = 0;
  for (std::size_t i = bytes; i-- > 0;) v = v << 8 | p[i];
  return v;
}

//! The file a handle belongs to, as HDF5's sec2 driver sees it: its descriptor, size and the sizes
//! of addresses and lengths in it.
struct RawFile {
  int fd = -1;
  std::uint64_t size = 0;
  std::size_t sizeof_addr = 8, sizeof_size = 8;
  FileHandle file;

  RawFile(hid_t object, const Where& where, const char* what) {
    file = FileHandle(H5Iget_file_id(object), where, what);
    PlistHandle fcpl(H5Fget_create_plist(file.get()), where, what);
    check(H5Pget_sizes(fcpl.get(), &sizeof_addr, &sizeof_size), where, what);
    void* handle = nullptr;
    check(H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle), where, what);
    fd = handle ? *static_cast<int*>(handle) : -1;
    struct stat st {};
    if (fd < 0 || ::fstat(fd, &st) != 0 || sizeof_addr > 8 || sizeof_size > 8)
      throw StoreError(where.file + ": cannot " + what + " " + where.object);
    size = std::uint64_t(st.st_size);
  }
  //! bytes [offset, offset + n) of the file, or false when they are not all in it.
  bool read(std::uint64_t offset, std::size_t n, std::vector<std::uint8_t>& out) const {
    out.resize(n);
    return offset <= size && n <= size - offset && ::pread(fd, out.data(), n, off_t(offset)) == ssize_t(n);
  }
};

//! Walks the global heap collection at `address` the way HDF5 1.10's H5HG__cache_heap_deserialize
//! does (H5HGcache.c) and throws when that walk would not end: HDF5 advances by each object's
//! stored size, and a free-space object (index 0) of size 0 makes it loop forever (the fuzz finding
//! hdf5-global-heap-loop-in-root-attribute). The collection has no checksum, so nothing else
//! catches this. Returns the collection's objects: index -> stored size.
std::map<std::uint64_t, std::uint64_t> check_global_heap(const RawFile& raw, std::uint64_t address,
                                                         const Where& where, const std::string& what) {
  const auto damaged = [&](const std::string& why) {
    return StoreError(where.file + ": " + what + ": the global heap collection at byte " +
                      std::to_string(address) + " " + why + " (damaged bank)");
  };
  std::vector<std::uint8_t> bytes;
  constexpr std::size_t kHeader = 8;  // "GCOL", version, 3 reserved bytes; then the collection size
  if (!raw.read(address, kHeader + raw.sizeof_size, bytes)) throw damaged("is past the end of the file");
  if (std::memcmp(bytes.data(), "GCOL", 4) != 0) throw damaged("has no GCOL signature");
  const std::uint64_t size = little_endian(bytes.data() + kHeader, raw.sizeof_size);
  if (size < kHeader + raw.sizeof_size || size > (1u << 26) || !raw.read(address, std::size_t(size), bytes))
    throw damaged("declares " + std::to_string(size) + " bytes, more than the file holds");
  const std::size_t object_header = 8 + raw.sizeof_size;  // index, references, reserved, size
  std::map<std::uint64_t, std::uint64_t> objects;
  std::size_t p = kHeader + raw.sizeof_size;
  while (p < size) {
    if (p + object_header > size) break;  // too small for an object: free space
    const std::uint64_t index = little_endian(bytes.data() + p, 2);
    const std::uint64_t object_size = little_endian(bytes.data() + p + 8, raw.sizeof_size);
    const std::uint64_t need =
        index > 0 ? object_header + ((object_size + 7) & ~std::uint64_t(7)) : object_size;
    if (need == 0) throw damaged("has an empty free-space object at byte " + std::to_string(address + p));
    if (object_size > size || need > size - p)
      throw damaged("has an object at byte " + std::to_string(address + p) + " running past its end");
    if (index > 0) objects[index] = object_size;
    p += std::size_t(need);
  }
  return objects;
}

//! A variable-length element's text: object `index` of the collection, holding at least `length`
//! bytes. HDF5 1.10's H5HG_read indexes its object table with the stored index unchecked (an
//! assertion only) and copies the object's stored size: a damaged index reads out of bounds (the
//! fuzz finding hdf5-global-heap-object-index-out-of-range).
void check_heap_object(const std::map<std::uint64_t, std::uint64_t>& objects, std::uint64_t address,
                       std::uint64_t index, std::uint64_t length, const Where& where,
                       const std::string& what) {
  const auto it = objects.find(index);
  if (it == objects.end() || it->second < length)
    throw StoreError(where.file + ": " + what + ": object " + std::to_string(index) +
                     " of the global heap collection at byte " + std::to_string(address) +
                     (it == objects.end() ? " does not exist" : " is shorter than the element") +
                     " (damaged bank)");
}

//! The raw data of attribute `name` in the object header at `address` (version 2, "OHDR", as files
//! with superblock version 2 have), or empty when it is not found there (another header version,
//! attributes in dense storage, a shared message): then nothing is checked.
std::vector<std::uint8_t> attribute_raw_data(const RawFile& raw, std::uint64_t address,
                                             const std::string& name) {
  std::vector<std::uint8_t> chunk;
  if (!raw.read(address, 6, chunk) || std::memcmp(chunk.data(), "OHDR", 4) != 0 || chunk[4] != 2) return {};
  const unsigned flags = chunk[5];
  std::size_t at = 6 + ((flags & 0x20) ? 16 : 0) + ((flags & 0x10) ? 4 : 0);
  const std::size_t width = std::size_t(1) << (flags & 3);
  if (!raw.read(address, at + width, chunk)) return {};
  const std::uint64_t chunk0 = little_endian(chunk.data() + at, width);
  std::vector<std::pair<std::uint64_t, std::uint64_t>> chunks{{address + at + width, chunk0}};  // messages
  const std::size_t message_header = 4 + ((flags & 0x04) ? 2 : 0);
  for (std::size_t c = 0; c < chunks.size() && c < 64; ++c) {
    const auto [start, length] = chunks[c];
    if (length > (1u << 24) || !raw.read(start, std::size_t(length), chunk)) return {};
    for (std::size_t p = 0; p + message_header <= chunk.size();) {
      const unsigned type = chunk[p];
      const std::size_t size = std::size_t(little_endian(chunk.data() + p + 1, 2));
      const unsigned message_flags = chunk[p + 3];
      const std::size_t body = p + message_header;
      if (body + size > chunk.size()) break;
      const std::uint8_t* m = chunk.data() + body;
      if (type == 0x10 &&
          size >= raw.sizeof_addr + raw.sizeof_size) {  // continuation: "OCHK" + messages + checksum
        const std::uint64_t offset = little_endian(m, raw.sizeof_addr);
        const std::uint64_t bytes = little_endian(m + raw.sizeof_addr, raw.sizeof_size);
        if (bytes >= 8) chunks.push_back({offset + 4, bytes - 8});
      } else if (type == 0x0C && !(message_flags & 0x02) && size >= 8 && (m[0] == 2 || m[0] == 3)) {
        // Attribute message version 2 or 3: version, flags, name, datatype and dataspace sizes,
        // (v3) encoding, then the name (with its NUL), datatype, dataspace and data, unpadded.
        const std::size_t name_size = std::size_t(little_endian(m + 2, 2));
        const std::size_t type_size = std::size_t(little_endian(m + 4, 2));
        const std::size_t space_size = std::size_t(little_endian(m + 6, 2));
        const std::size_t fixed = m[0] == 3 ? 9 : 8;
        if (!(m[1] & 0x03) && fixed + name_size + type_size + space_size <= size &&
            name_size == name.size() + 1 && std::memcmp(m + fixed, name.c_str(), name.size() + 1) == 0) {
          const std::size_t data = fixed + name_size + type_size + space_size;
          return std::vector<std::uint8_t>(m + data, m + size);
        }
      }
      p = body + size;
    }
  }
  return {};
}

}  // namespace

void check_vlen_attribute(hid_t object, const char* name, const Where& where) {
  const char* what = "check the stored string of";
  H5O_info_t info{};
  check(H5Oget_info2(object, &info, H5O_INFO_BASIC), where, what);
  const RawFile raw(object, where, what);
  const std::vector<std::uint8_t> data = attribute_raw_data(raw, info.addr, name);
  const std::size_t descriptor = 4 + raw.sizeof_addr + 4;  // length, collection address, index
  if (data.size() < descriptor) return;                    // not found where a bank keeps it: left to HDF5
  const std::uint64_t length = little_endian(data.data(), 4);
  if (length == 0) return;  // an empty string is not stored in a heap
  if (length > raw.size)
    throw StoreError(where.file + ": attribute '" + name + "' of " + where.object + " declares " +
                     std::to_string(length) + " bytes, more than the file holds (damaged bank)");
  const std::uint64_t address = little_endian(data.data() + 4, raw.sizeof_addr);
  const std::string what_attribute = "attribute '" + std::string(name) + "' of " + where.object;
  check_heap_object(check_global_heap(raw, address, where, what_attribute), address,
                    little_endian(data.data() + 4 + raw.sizeof_addr, 4), length, where, what_attribute);
}

void check_vlen_lengths(hid_t dataset, std::uint64_t elements, std::size_t max_element_bytes,
                        const Where& where) {
  const char* what = "check the stored lengths of";
  PlistHandle dcpl(H5Dget_create_plist(dataset), where, what);
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout == H5D_COMPACT) return;
  if (layout != H5D_CONTIGUOUS)
    throw StoreError(where.file + ": " + where.object +
                     " holds variable-length data in chunks, which a bank never has (damaged bank)");
  const haddr_t offset = H5Dget_offset(dataset);
  if (offset == HADDR_UNDEF || elements == 0) return;  // nothing stored: reads give empty elements
  const RawFile raw_file(dataset, where, what);
  const std::uint64_t file_size = raw_file.size;
  const std::size_t sizeof_addr = raw_file.sizeof_addr;
  const std::uint64_t descriptor = 4 + sizeof_addr + 4;  // length, global heap collection address, index
  if (elements > file_size / descriptor || offset > file_size - elements * descriptor)
    throw StoreError(where.file + ": " + where.object + " declares " + std::to_string(elements) +
                     " variable-length elements, more than the file holds (damaged bank)");
  std::vector<std::uint8_t> raw;
  if (!raw_file.read(offset, std::size_t(elements * descriptor), raw))
    throw StoreError(where.file + ": cannot read " + where.object);
  std::uint64_t total = 0;
  std::map<std::uint64_t, std::map<std::uint64_t, std::uint64_t>> collections;  // address -> its objects
  for (std::uint64_t i = 0; i < elements; ++i) {
    const std::uint8_t* d = raw.data() + i * descriptor;
    if (d[0] | d[1] | d[2] | d[3])
      collections.emplace(little_endian(d + 4, sizeof_addr), std::map<std::uint64_t, std::uint64_t>{});
    const std::uint32_t length = std::uint32_t(d[0]) | std::uint32_t(d[1]) << 8 | std::uint32_t(d[2]) << 16 |
                                 std::uint32_t(d[3]) << 24;
    total += length;
    if (length > max_element_bytes || total > file_size)
      throw StoreError(where.file + ": " + where.object + " element " + std::to_string(i) + " declares " +
                       std::to_string(length) + " bytes, more than it can hold (damaged bank)");
  }
  for (auto& [address, objects] : collections)
    objects = check_global_heap(raw_file, address, where, where.object);
  for (std::uint64_t i = 0; i < elements; ++i) {
    const std::uint8_t* d = raw.data() + i * descriptor;
    const std::uint64_t length = little_endian(d, 4);
    if (length == 0) continue;
    const std::uint64_t address = little_endian(d + 4, sizeof_addr);
    check_heap_object(collections.at(address), address, little_endian(d + 4 + sizeof_addr, 4), length, where,
                      where.object + " element " + std::to_string(i));
  }
}

}  // namespace skinbank::store::detail

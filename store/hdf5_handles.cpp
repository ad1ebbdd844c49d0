#include "store/hdf5_handles.h"

#include <algorithm>
#include <cctype>
#include <sys/stat.h>
#include <unistd.h>
#include <cstdlib>
#include <memory>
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

}  // namespace

void fail(const Where& where, const std::string& what) {
  StackText text;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect, &text);
  H5Eclear2(H5E_DEFAULT);

  const std::string object = where.object.empty() ? std::string() : " " + where.object;
  if (std::any_of(text.descriptions.begin(), text.descriptions.end(), mentions_checksum)) {
    throw StoreError("checksum mismatch in " +
                     (where.object.empty() ? std::string("the file") : where.object) + " (" + where.file +
                     "): the stored data is corrupt");
  }
  std::string message = where.file + ": cannot " + what + object;
  if (!text.descriptions.empty()) message += ": " + text.descriptions.back();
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

void check_vlen_lengths(hid_t dataset, std::uint64_t elements, std::size_t max_element_bytes, const Where& where) {
  const char* what = "check the stored lengths of";
  PlistHandle dcpl(H5Dget_create_plist(dataset), where, what);
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout == H5D_COMPACT) return;
  if (layout != H5D_CONTIGUOUS)
    throw StoreError(where.file + ": " + where.object +
                     " holds variable-length data in chunks, which a bank never has (damaged bank)");
  const haddr_t offset = H5Dget_offset(dataset);
  if (offset == HADDR_UNDEF || elements == 0) return;  // nothing stored: reads give empty elements
  const hid_t file_id = H5Iget_file_id(dataset);
  FileHandle file(file_id, where, what);
  PlistHandle fcpl(H5Fget_create_plist(file.get()), where, what);
  std::size_t sizeof_addr = 8, sizeof_size = 8;
  check(H5Pget_sizes(fcpl.get(), &sizeof_addr, &sizeof_size), where, what);
  void* handle = nullptr;
  check(H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle), where, what);
  const int fd = handle ? *static_cast<int*>(handle) : -1;
  struct stat st {};
  if (fd < 0 || ::fstat(fd, &st) != 0) throw StoreError(where.file + ": cannot " + what + " " + where.object);
  const std::uint64_t file_size = std::uint64_t(st.st_size);
  const std::uint64_t descriptor = 4 + sizeof_addr + 4;  // length, global heap collection address, index
  if (elements > file_size / descriptor || offset > file_size - elements * descriptor)
    throw StoreError(where.file + ": " + where.object + " declares " + std::to_string(elements) +
                     " variable-length elements, more than the file holds (damaged bank)");
  std::vector<std::uint8_t> raw(std::size_t(elements * descriptor));
  if (::pread(fd, raw.data(), raw.size(), off_t(offset)) != ssize_t(raw.size()))
    throw StoreError(where.file + ": cannot read " + where.object);
  std::uint64_t total = 0;
  for (std::uint64_t i = 0; i < elements; ++i) {
    const std::uint8_t* d = raw.data() + i * descriptor;
    const std::uint32_t length = std::uint32_t(d[0]) | std::uint32_t(d[1]) << 8 | std::uint32_t(d[2]) << 16 |
                                 std::uint32_t(d[3]) << 24;
    total += length;
    if (length > max_element_bytes || total > file_size)
      throw StoreError(where.file + ": " + where.object + " element " + std::to_string(i) + " declares " +
                       std::to_string(length) + " bytes, more than it can hold (damaged bank)");
  }
}

}  // namespace skinbank::store::detail

#pragma once
// Internal to skinbank_store: RAII owners for HDF5 ids and the translation of HDF5 failures into
// StoreError. Every HDF5 call of the store goes through check()/check_id(), so a failure always
// names the bank file, the object path inside it and what was being done, plus the innermost HDF5
// message (the one that says why, e.g. "file signature not found").
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <utility>

#include "core/errors.h"

namespace skinbank::store::detail {

//! Turns HDF5's automatic error printing off for the calling thread (the library keeps one error
//! stack per thread in thread-safe builds), once. Called at every entry into the store.
void silence_hdf5_errors();

//! Where a failure happened: the bank file and an object path inside it ("/subjects/igea/skin/uvd").
struct Where {
  std::string file;
  std::string object;
};

//! Throws StoreError "<file>: cannot <what> <object>: <innermost HDF5 message>", or
//! "checksum mismatch in <object> (<file>)" when the HDF5 error stack reports a failed checksum
//! (Fletcher32 on a data chunk, or a metadata checksum). Clears the HDF5 error stack.
[[noreturn]] void fail(const Where& where, const std::string& what);

//! The "checksum mismatch in <object> (<file>)" error, for fail() and for chunks checked outside HDF5.
StoreError checksum_mismatch(const Where& where);

//! Throws through fail() when status < 0.
inline void check(herr_t status, const Where& where, const char* what) {
  if (status < 0) fail(where, what);
}
inline htri_t check_tri(htri_t status, const Where& where, const char* what) {
  if (status < 0) fail(where, what);
  return status;
}

//! A non-copyable owner of one HDF5 id, closed with Close. Movable, so it can live in containers.
template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() = default;
  //! Takes ownership of id; \throw StoreError (through fail()) when id < 0, i.e. the call that
  //! produced it failed.
  Handle(hid_t id, const Where& where, const char* what) : id_(id) {
    if (id_ < 0) fail(where, what);
  }
  ~Handle() { reset(); }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  hid_t get() const { return id_; }
  //! Gives up the id without closing it (a bank sealed after a failed write; see bank.cpp).
  void release() { id_ = H5I_INVALID_HID; }
  explicit operator bool() const { return id_ >= 0; }
  //! Closes now. Errors on close are ignored here (destructors must not throw); call close() where a
  //! failure matters.
  void reset() {
    if (id_ >= 0) {
      Close(id_);
      id_ = H5I_INVALID_HID;
    }
  }
  //! Closes and reports a failure (closing a file flushes it, which can fail).
  void close(const Where& where, const char* what) {
    if (id_ >= 0) {
      hid_t id = std::exchange(id_, H5I_INVALID_HID);
      check(Close(id), where, what);
    }
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

using FileHandle = Handle<H5Fclose>;
using GroupHandle = Handle<H5Gclose>;
using DatasetHandle = Handle<H5Dclose>;
using DataspaceHandle = Handle<H5Sclose>;
using PlistHandle = Handle<H5Pclose>;
using TypeHandle = Handle<H5Tclose>;
using AttributeHandle = Handle<H5Aclose>;

//! A variable-length UTF-8 string type (what h5py writes for str attributes).
TypeHandle utf8_string_type(const Where& where);

//! A dataset transfer property list for reading variable-length data (string datasets) whose
//! allocations are capped: HDF5 allocates each element from the length stored in the (unchecksummed)
//! raw data, so a damaged length would otherwise make it allocate gigabytes. An element above
//! max_bytes fails the read (a StoreError through fail()). Pass the same list to H5Dvlen_reclaim.
PlistHandle capped_vlen_transfer(std::size_t max_bytes, const Where& where);

//! Checks the stored lengths of a variable-length dataset's elements before H5Dread sees them:
//! HDF5 1.10 allocates a conversion buffer from each length (stored in unchecksummed raw data)
//! before reading anything, outside any memory manager. Reads the raw descriptors (length, heap
//! address, heap index) of a contiguous dataset from the file; every length must be at most
//! max_element_bytes and all together at most the file's size, and the global heap collections
//! holding them must be sound (see check_vlen_attribute). Compact data lives in the
//! checksummed object header and passes; chunked variable-length data is refused (the bank layout
//! has none). 	hrow StoreError naming where.object when a length is implausible.
void check_vlen_lengths(hid_t dataset, std::uint64_t elements, std::size_t max_element_bytes,
                        const Where& where);

//! Checks the stored form of the variable-length string attribute `name` of `object` before
//! H5Aread decodes it: its length against the file size and the global heap collection holding its
//! text (which has no checksum) for damage that makes HDF5 1.10 loop forever. Reads the attribute
//! message from the object's version-2 header (checksummed, already verified by HDF5 when the object
//! was opened); an attribute stored otherwise is left to HDF5.
//! \throw StoreError naming where.object when the length or the heap collection is damaged.
void check_vlen_attribute(hid_t object, const char* name, const Where& where);

}  // namespace skinbank::store::detail

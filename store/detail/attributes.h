#pragma once
// Internal to skinbank_store: string attributes, and a checksum over the attributes of one object.
//
// Strings are written fixed-length (NUL-padded UTF-8, as long as the value) and read in either form:
// HDF5 1.10's H5Ocopy (h5copy, h5py's Group.copy) crashes copying a group with several
// variable-length string attributes in the newer file format, and banks written before hold
// variable-length ones.
//
// HDF5 checksums the object header, so damage to the file shows; an attribute rewritten with h5py or
// h5edit (a source hash, the parameters, a rotation) does not. commit() stores a checksum over every
// attribute of the subject group as its last attribute, and verify recomputes it. It is defined over
// the attributes' values, not their storage: attributes in name order (byte-wise), each contributing
// its name, its type class, its element count and its value in a canonical form (strings as their
// text, variable- or fixed-length, without padding; integers and floats as native values of their
// stored size and signedness). So an attribute added to the layout later is covered without a
// change here, and a bank copied or repacked by HDF5 tools keeps its checksum.
#include <hdf5.h>

#include <optional>
#include <string>

#include "store/detail/hdf5_handles.h"

namespace skinbank::store::detail {

//! Writes (or replaces) the scalar string attribute `name` of obj.
//! \throw InvalidInput for a value holding a NUL byte; StoreError on an HDF5 failure.
void write_string_attribute(hid_t obj, const char* name, const std::string& value, const Where& where);

//! The scalar string attribute `name` of obj, variable- or fixed-length (NUL- or space-padded).
//! \throw StoreError when it is missing, not a single string, or damaged (check_vlen_attribute).
std::string read_string_attribute(hid_t obj, const char* name, const Where& where);

//! read_string_attribute, or nothing when obj has no attribute `name` (any failure to open it).
std::optional<std::string> read_string_attribute_if_present(hid_t obj, const char* name, const Where& where);

//! The attribute holding the checksum (left out of it).
inline constexpr const char* kAttributesChecksum = "attributes_checksum";

//! "xxh3-64:<16 hex digits>" over the attributes of `object` but kAttributesChecksum.
//! \throw StoreError (where) when an attribute cannot be read.
std::string attributes_checksum(hid_t object, const Where& where);

}  // namespace skinbank::store::detail

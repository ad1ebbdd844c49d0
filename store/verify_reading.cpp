// Reading any dataset of a bank, block by block, and checking its chunk index, for the verification
// (store/verify.h).
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <set>

#include "core/json_text.h"
#include "store/bank.h"
#include "store/detail/attributes.h"
#include "store/detail/bank_internal.h"
#include "store/detail/hdf5_handles.h"
#include "store/detail/verifier.h"

namespace skinbank::store::detail {

void check_chunk_index(hid_t dataset, bool all_chunks, std::uint64_t file_bytes, const Where& where,
                       DatasetProblems& problems) {
  PlistHandle dcpl(H5Dget_create_plist(dataset), where, "inspect dataset");
  if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return;
  hsize_t chunk_dims[8] = {};
  const int rank = H5Pget_chunk(dcpl.get(), 8, chunk_dims);
  DataspaceHandle space(H5Dget_space(dataset), where, "inspect dataset");
  hsize_t dims[8] = {};
  if (rank < 1 || H5Sget_simple_extent_ndims(space.get()) != rank ||
      H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 || chunk_dims[0] == 0) {
    problems.add("has an unreadable chunk layout");
    return;
  }
  const bool filtered = H5Pget_nfilters(dcpl.get()) > 0;
  hsize_t chunks = 0;
  check(H5Dget_num_chunks(dataset, space.get(), &chunks), where, "list the chunks of");
  const hsize_t expected = (dims[0] + chunk_dims[0] - 1) / chunk_dims[0];
  if (all_chunks && chunks != expected) {
    problems.add("has " + std::to_string(chunks) + " stored chunks, its " + std::to_string(dims[0]) +
                 " rows need " + std::to_string(expected) + " (damaged chunk index)");
    return;
  }
  std::vector<bool> seen(all_chunks ? std::size_t(expected) : 0, false);
  for (hsize_t i = 0; i < chunks; ++i) {
    hsize_t offset[8] = {};
    unsigned mask = 0;
    haddr_t address = 0;
    hsize_t size = 0;
    check(H5Dget_chunk_info(dataset, space.get(), i, offset, &mask, &address, &size), where,
          "list the chunks of");
    if (file_bytes > 0 && (size > file_bytes || address > file_bytes - size))
      problems.add("chunk at row " + std::to_string(offset[0]) + " claims " + std::to_string(size) +
                   " bytes at offset " + std::to_string(address) + ", beyond the file's " +
                   std::to_string(file_bytes) + " (damaged chunk index)");
    if (filtered && mask != 0)
      problems.add("chunk at row " + std::to_string(offset[0]) +
                   " is marked as stored without its filters (damaged chunk index)");
    if (all_chunks) {
      const hsize_t k = offset[0] / chunk_dims[0];
      if (offset[0] % chunk_dims[0] != 0 || k >= expected || seen[std::size_t(k)])
        problems.add("chunk index lists a chunk at row " + std::to_string(offset[0]) +
                     " twice or out of place (damaged chunk index)");
      else
        seen[std::size_t(k)] = true;
    }
  }
}

bool Verifier::extent(hid_t dataset, const std::string& object, std::vector<hsize_t>& dims,
                      std::uint64_t row_bytes, DatasetProblems& problems) {
  DataspaceHandle space(H5Dget_space(dataset), at(object), "inspect dataset");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 8) {
    problems.add("has an unreadable dataspace");
    return false;
  }
  dims.assign(std::size_t(std::max(rank, 1)), 1);
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0) {
    problems.add("has an unreadable dataspace");
    return false;
  }
  if (rank == 0) dims = {1};
  // Rows * row_bytes, refused when it overflows or exceeds what the stored bytes can inflate to.
  const std::uint64_t stored = H5Dget_storage_size(dataset);
  // HDF5 allocates a chunk's stored size before reading it: stored bytes beyond the file are damage
  // (a damaged chunk index can ask for more than the whole file).
  const std::uint64_t file_bytes = file_bytes_of(dataset);
  if (file_bytes > 0 && stored > file_bytes) {
    problems.add("claims " + std::to_string(stored) + " stored bytes, more than the file's " +
                 std::to_string(file_bytes) + " (damaged chunk index)");
    return false;
  }
  const std::uint64_t limit = stored * kMaxInflation + kBlockRows * row_bytes;
  if (row_bytes > 0 && dims[0] > limit / row_bytes) {
    problems.add("declares " + std::to_string(dims[0]) + " rows, more than its " + std::to_string(stored) +
                 " stored bytes can hold");
    return false;
  }
  return true;
}

void Verifier::read_variable_length(hid_t ds, hid_t type, const Where& where, DatasetProblems& problems) {
  // Small lists (names): read whole, then free what HDF5 allocated.
  const H5T_class_t klass = H5Tget_class(type);
  const htri_t variable = klass == H5T_STRING ? H5Tis_variable_str(type) : 0;
  DataspaceHandle space(H5Dget_space(ds), where, "read");
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  const std::uint64_t stored = H5Dget_storage_size(ds);
  if (n < 0 || std::uint64_t(n) > stored * kMaxInflation / 4 + 65536) {
    problems.add("declares " + std::to_string(n) + " variable-length elements, implausible for its size");
    return;
  }
  const std::size_t element = H5Tget_size(type);
  // HDF5 allocates each element from a length stored in the raw data: capped (a variable-length
  // element cannot be larger than the file).
  if (klass != H5T_STRING) {
    problems.add("holds variable-length sequences, which the bank layout has none of");
    return;
  }
  check_vlen_lengths(ds, std::uint64_t(n), file_bytes_, where);
  PlistHandle dxpl = capped_vlen_transfer(file_bytes_, where);
  TypeHandle memory(variable > 0 ? H5Tcopy(type) : H5Tget_native_type(type, H5T_DIR_ASCEND), where,
                    "find a memory type for");
  std::vector<std::uint8_t> buffer(std::size_t(n) * H5Tget_size(memory.get()) + 16, 0);
  check(H5Dread(ds, memory.get(), H5S_ALL, H5S_ALL, dxpl.get(), buffer.data()), where, "read");
  H5Dvlen_reclaim(memory.get(), space.get(), dxpl.get(), buffer.data());
  report_.bytes += std::uint64_t(n) * element;
}

void Verifier::read_blocks(hid_t ds, hid_t memory, const std::vector<hsize_t>& dims, std::uint64_t row_bytes,
                           const Where& where, DatasetProblems& problems) {
  const std::uint64_t block =
      std::max<std::uint64_t>(1, std::min<std::uint64_t>(kBlockRows, (16u << 20) / row_bytes));
  std::vector<std::uint8_t> buffer(std::size_t(std::min<std::uint64_t>(dims[0], block) * row_bytes));
  DataspaceHandle space(H5Dget_space(ds), where, "read");
  const PlistHandle dxpl = capped_vlen_transfer(file_bytes_, where);
  const bool scalar = H5Sget_simple_extent_ndims(space.get()) == 0;
  for (std::uint64_t first = 0; first < dims[0]; first += block) {
    const std::uint64_t n = std::min<std::uint64_t>(block, dims[0] - first);
    try {
      if (scalar) {
        check(H5Dread(ds, memory, H5S_ALL, H5S_ALL, dxpl.get(), buffer.data()), where, "read");
      } else {
        std::vector<hsize_t> start(dims.size(), 0), count(dims);
        start[0] = first;
        count[0] = n;
        DataspaceHandle file_space(H5Dget_space(ds), where, "read");
        check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                                  nullptr),
              where, "read");
        DataspaceHandle memory_space(H5Screate_simple(int(count.size()), count.data(), nullptr), where,
                                     "read");
        check(H5Dread(ds, memory, memory_space.get(), file_space.get(), dxpl.get(), buffer.data()), where,
              "read");
      }
      report_.bytes += n * row_bytes;
    } catch (const StoreError& e) {
      problems.add("rows " + std::to_string(first) + ".." + std::to_string(first + n - 1) + ": " +
                   message_of(e));
    }
  }
}

void Verifier::verify_generic(const std::string& object) {
  read_.insert(object);
  DatasetProblems problems(report_, subject_of(object), object, options_.problems_per_dataset);
  const Where where = at(object);
  try {
    DatasetHandle ds(H5Dopen2(file_.get(), object.c_str(), dapl_.get()), where, "open dataset");
    ++report_.datasets;
    TypeHandle type(H5Dget_type(ds.get()), where, "inspect dataset");
    const H5T_class_t klass = H5Tget_class(type.get());
    if ((klass == H5T_STRING && H5Tis_variable_str(type.get()) > 0) || klass == H5T_VLEN)
      return read_variable_length(ds.get(), type.get(), where, problems);
    if (H5Tdetect_class(type.get(), H5T_VLEN) != 0) {
      problems.add("has a type with variable-length members, which the bank layout has none of");
      return;
    }
    TypeHandle memory(
        klass == H5T_STRING ? H5Tcopy(type.get()) : H5Tget_native_type(type.get(), H5T_DIR_ASCEND), where,
        "find a memory type for");
    const std::size_t element = H5Tget_size(memory.get());
    std::vector<hsize_t> dims;
    if (element == 0 || element > (1u << 16) || !extent(ds.get(), object, dims, element, problems)) {
      if (element == 0 || element > (1u << 16)) problems.add("has an implausible element size");
      return;
    }
    // Elements per row (all but the first dimension), bounded so one block stays small.
    std::uint64_t row_elements = 1;
    for (std::size_t i = 1; i < dims.size(); ++i) {
      if (dims[i] == 0) return;  // no data
      if (dims[i] > (std::uint64_t(1) << 24) / row_elements) {
        problems.add("has rows of more than 2^24 elements");
        return;
      }
      row_elements *= dims[i];
    }
    const std::uint64_t row_bytes = row_elements * element;
    if (dims[0] > 0 && dims[0] > (H5Dget_storage_size(ds.get()) * kMaxInflation + (1u << 24)) / row_bytes) {
      problems.add("declares " + std::to_string(dims[0]) + " rows, more than its stored bytes can hold");
      return;
    }
    const std::size_t before = problems.count();
    check_chunk_index(ds.get(), false, file_bytes_, where, problems);
    if (problems.count() != before) return;  // reading would trust the damaged index
    read_blocks(ds.get(), memory.get(), dims, row_bytes, where, problems);
  } catch (const StoreError& e) {
    problems.add(message_of(e));
  }
}

}  // namespace skinbank::store::detail

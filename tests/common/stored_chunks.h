#pragma once
// The byte ranges of a bank's stored chunks, read with plain HDF5 (no skinbank code), so corruption
// tests can flip bytes inside a chosen dataset's data.
#include <hdf5.h>

#include <filesystem>
#include <string>
#include <vector>

namespace skinbank::testing {

//! A byte range of the file holding one stored chunk of a dataset.
struct StoredChunk {
  std::string dataset;
  haddr_t address = 0;
  hsize_t size = 0;
};

//! Every stored chunk of every chunked dataset under /subjects.
inline std::vector<StoredChunk> stored_chunks(const std::filesystem::path& path) {
  std::vector<StoredChunk> out;
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
  H5Pclose(fapl);
  std::vector<std::string> names;
  H5Ovisit(
      file, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        if (info->type == H5O_TYPE_DATASET && std::string(name).starts_with("subjects/"))
          static_cast<std::vector<std::string>*>(data)->push_back(std::string("/") + name);
        return 0;
      },
      &names);
  for (const std::string& name : names) {
    hid_t ds = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
    hid_t space = H5Dget_space(ds);
    hsize_t n = 0;
    if (H5Dget_num_chunks(ds, space, &n) >= 0)
      for (hsize_t i = 0; i < n; ++i) {
        StoredChunk c{name};
        hsize_t offset[2];
        unsigned mask = 0;
        if (H5Dget_chunk_info(ds, space, i, offset, &mask, &c.address, &c.size) >= 0 && c.size > 0)
          out.push_back(c);
      }
    H5Sclose(space);
    H5Dclose(ds);
  }
  H5Fclose(file);
  return out;
}

}  // namespace skinbank::testing

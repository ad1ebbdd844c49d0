# The HDF5 skin bank (docs/bank-format.md). Knows nothing of stream/ or the geometry in compute/.
add_library(skinbank_store
  attributes.cpp
  bank.cpp
  bank_create.cpp
  bank_edit.cpp
  bank_hdf5.cpp
  bank_reader.cpp
  bank_writer.cpp
  chunk_codec.cpp
  hdf5_handles.cpp
  library_version.cpp
  plain_summary.cpp
  verify.cpp
  verify_datasets.cpp
  verify_reading.cpp
  verify_subject.cpp
  writer_lock.cpp)
target_link_libraries(skinbank_store
  PUBLIC skinbank_core
  PRIVATE HDF5::HDF5 PkgConfig::LIBDEFLATE PkgConfig::XXHASH TBB::tbb nlohmann_json::nlohmann_json)

// The HDF5 library the bank code runs on (store/bank.h).
#include <hdf5.h>

#include <string>

#include "store/bank.h"

namespace skinbank::store {

std::string hdf5_version() {
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
}

}  // namespace skinbank::store

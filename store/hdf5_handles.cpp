#include "store/hdf5_handles.h"

#include <algorithm>
#include <cctype>
#include <vector>

namespace skinbank::store::detail {

void silence_hdf5_errors() {
  // The automatic handler prints the whole HDF5 stack to stderr; we report one sentence instead.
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

}  // namespace skinbank::store::detail

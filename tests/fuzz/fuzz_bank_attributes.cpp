// libFuzzer harness of `info` and `verify` on banks whose attributes were rewritten: each edit of the
// input names an attribute of the seed bank (tests/fuzz/bank_edits.h) and gives it a new value of
// any type and size (strings fixed- or variable-length, deeply nested JSON, numbers, arrays), or
// deletes it. Reading and verifying the result must end in a skinbank Error at worst, never a crash,
// a hang or an unbounded allocation.
//   input: repeated [attribute u8][kind u8][length u8][length bytes]
#include <cstdint>
#include <string>
#include <vector>

#include "tests/fuzz/bank_edits.h"
#include "tests/fuzz/read_bank.h"

using namespace skinbank;

namespace {

struct Target {
  const char* object;
  const char* name;
};
constexpr Target kTargets[] = {
    {"/subjects/a", "id"},
    {"/subjects/a", "source_file"},
    {"/subjects/a", "source_hash"},
    {"/subjects/a", "vertex_count"},
    {"/subjects/a", "triangle_count"},
    {"/subjects/a", "mapped_count"},
    {"/subjects/a", "covered_count"},
    {"/subjects/a", "base_loop_levels"},
    {"/subjects/a", "domain_levels"},
    {"/subjects/a", "fit_rms"},
    {"/subjects/a", "fit_max"},
    {"/subjects/a", "parameters"},
    {"/subjects/a", "tool_version"},
    {"/subjects/a", "created_utc"},
    {"/subjects/a", "to_scan_scale"},
    {"/subjects/a", "to_scan_rotation"},
    {"/subjects/a", "to_scan_translation"},
    {"/subjects/a", "attributes_checksum"},
    {"/subjects/b", "parameters"},
    {"/subjects/b", "vertex_count"},
    {"/", "format"},
    {"/", "layout_version"},
    {"/template", "source"},
    {"/subjects/a", "extra"},
};

void set_attribute(hid_t file, const Target& t, std::uint8_t kind, const std::string& payload) {
  const hid_t object = H5Oopen(file, t.object, H5P_DEFAULT);
  if (object < 0) return;
  if (H5Aexists(object, t.name) > 0) H5Adelete(object, t.name);
  hid_t type = -1, space = -1;
  std::string value = payload;
  std::vector<char*> pointers;
  const void* buffer = nullptr;
  switch (kind % 8) {
    case 0:  // fixed-length string
      type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, value.empty() ? 1 : value.size());
      value.resize(value.empty() ? 1 : value.size());
      space = H5Screate(H5S_SCALAR);
      buffer = value.data();
      break;
    case 1:  // variable-length string
      type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, H5T_VARIABLE);
      pointers.push_back(value.data());
      space = H5Screate(H5S_SCALAR);
      buffer = pointers.data();
      break;
    case 2:  // JSON nested as deep as the first byte times 1,000
      value = std::string(std::size_t(payload.empty() ? 1 : std::uint8_t(payload[0])) * 1000, '[') + payload;
      type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, value.size());
      space = H5Screate(H5S_SCALAR);
      buffer = value.data();
      break;
    case 3:    // double scalar from the bytes
    case 4: {  // double array of as many elements as the bytes give (a 3x3 when 72 bytes)
      value.resize((value.size() + 7) / 8 * 8 + (value.empty() ? 8 : 0), '\0');
      type = H5Tcopy(H5T_NATIVE_DOUBLE);
      const hsize_t n = kind % 8 == 3 ? 1 : value.size() / 8;
      const hsize_t dims[2] = {3, n / 3};
      space = kind % 8 == 3
                  ? H5Screate(H5S_SCALAR)
                  : (n % 3 == 0 ? H5Screate_simple(2, dims, nullptr) : H5Screate_simple(1, &n, nullptr));
      buffer = value.data();
      break;
    }
    case 5:  // unsigned 64-bit scalar
      value.resize(8, '\0');
      type = H5Tcopy(H5T_NATIVE_UINT64);
      space = H5Screate(H5S_SCALAR);
      buffer = value.data();
      break;
    case 6:  // signed 32-bit scalar
      value.resize(4, '\0');
      type = H5Tcopy(H5T_NATIVE_INT32);
      space = H5Screate(H5S_SCALAR);
      buffer = value.data();
      break;
    case 7:  // deleted
      break;
  }
  if (type >= 0 && space >= 0) {
    const hid_t attr = H5Acreate2(object, t.name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    if (attr >= 0) {
      H5Awrite(attr, type, buffer);
      H5Aclose(attr);
    }
  }
  if (space >= 0) H5Sclose(space);
  if (type >= 0) H5Tclose(type);
  H5Oclose(object);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch_file(".h5");
  const hid_t file = fuzz::open_seed_copy(path);
  fuzz::InputBytes in(data, size);
  for (int edits = 0; !in.done() && edits < 16; ++edits) {
    const Target& target = kTargets[in.u8() % std::size(kTargets)];
    const std::uint8_t kind = in.u8();
    const std::string payload = in.bytes(in.u8());
    set_attribute(file, target, kind, payload);
  }
  H5Fclose(file);
  fuzz::read_and_verify(path);
  return 0;
}

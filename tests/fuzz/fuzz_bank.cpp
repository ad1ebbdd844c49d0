// libFuzzer harness of opening and reading a bank (store/bank.h) and of verify (store/verify.h).
// Every failure of a damaged file must be a StoreError (or another skinbank Error); anything else,
// a crash or a sanitizer report is a finding. The seeds are small banks made by make_fuzz_seeds.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "store/bank.h"
#include "store/verify.h"
#include "tests/fuzz/fuzz_input.h"

using namespace skinbank;
using namespace skinbank::store;

namespace {

void read_everything(const std::filesystem::path& path) {
  Bank bank = Bank::open(path, OpenMode::ReadOnly);
  try {
    bank.read_template();
  } catch (const Error&) {
  }
  for (const std::string& id : bank.list()) {
    try {
      bank.info(id);
      bank.base_vertices(id);
      SubjectReader reader = bank.open_subject(id);
      const SubjectInfo& info = reader.info();
      std::vector<SkinTuple> tuples(4096);
      for (std::uint64_t first = 0; first < info.vertex_count; first += tuples.size()) {
        const auto n = std::min<std::uint64_t>(tuples.size(), info.vertex_count - first);
        reader.read_skin(first, std::span(tuples).first(n));
      }
      std::vector<std::uint32_t> index(4096);
      std::vector<Vec3f> position(4096);
      for (std::uint64_t first = 0; first < reader.unmapped_count(); first += index.size()) {
        const auto n = std::min<std::uint64_t>(index.size(), reader.unmapped_count() - first);
        reader.read_unmapped(first, std::span(index).first(n), std::span(position).first(n));
      }
      std::vector<Tri> faces(4096);
      for (std::uint64_t first = 0; first < info.triangle_count; first += faces.size()) {
        const auto n = std::min<std::uint64_t>(faces.size(), info.triangle_count - first);
        reader.read_faces(first, std::span(faces).first(n));
      }
    } catch (const Error&) {
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch_file(".h5");
  fuzz::write_input(path, data, size);
  try {
    read_everything(path);
  } catch (const Error&) {
  }
  try {
    verify_bank(path);
  } catch (const Error&) {
  }
  return 0;
}

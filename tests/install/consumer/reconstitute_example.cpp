// reconstitute_example BANK ID OUTPUT_FOLDER: opens a skin bank, reconstitutes subject ID as it was
// scanned and 50% exaggerated against the bank's center face, and writes both as PLY files.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "core/types.h"
#include "pipeline/reconstitute.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"

namespace pipeline = skinbank::pipeline;
namespace store = skinbank::store;

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: reconstitute_example BANK ID OUTPUT_FOLDER\n");
    return 2;
  }
  const std::filesystem::path bank_file = argv[1], output = argv[3];
  const std::string id = argv[2];
  try {
    {
      // Read-only: no lock is taken, and a writer may have the bank open at the same time.
      const store::Bank bank = store::Bank::open(bank_file, store::OpenMode::ReadOnly);
      std::printf("%s: %zu subjects\n", bank_file.c_str(), bank.list().size());
      const store::SubjectInfo info = bank.info(id);
      std::printf("%s: %llu scan vertices, %llu triangles\n", id.c_str(),
                  static_cast<unsigned long long>(info.vertex_count),
                  static_cast<unsigned long long>(info.triangle_count));
    }

    // The exact round trip, into memory: the scan's vertices in the scan's order.
    pipeline::ReconstituteOptions options;
    options.bank = bank_file;
    options.skin = id;
    skinbank::Mesh face;
    const pipeline::ReconstituteResult same = pipeline::reconstitute_to_mesh(options, face);
    std::filesystem::create_directories(output);
    skinbank::stream::write_mesh(output / (id + ".ply"), face);
    std::printf("round trip: %zu vertices, %zu triangles (%llu unmapped)\n", face.vertices.size(),
                face.faces.size(), static_cast<unsigned long long>(same.unmapped));

    // 50% exaggerated against the center face of all the bank's subjects, streamed to a file whose
    // header records what made it.
    options.exaggeration.factor = 0.5;
    options.output = output / (id + "_50.ply");
    const pipeline::ReconstituteResult more = pipeline::reconstitute_to_file(options);
    std::printf("exaggerated: %llu vertices written to %s\n", static_cast<unsigned long long>(more.vertices),
                options.output.c_str());
    for (const std::string& line : more.provenance) std::printf("  %s\n", line.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reconstitute_example: %s\n", e.what());
    return 1;
  }
  return 0;
}

// consumer BANK ID: reconstitutes a subject through the installed library and prints its counts, and
// the template the installed code finds.
#include <cstdio>
#include <exception>

#include "pipeline/reconstitute.h"
#include "pipeline/template_files.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: consumer BANK ID\n");
    return 2;
  }
  try {
    skinbank::pipeline::ReconstituteOptions o;
    o.bank = argv[1];
    o.skin = argv[2];
    skinbank::Mesh face;
    const auto r = skinbank::pipeline::reconstitute_to_mesh(o, face);
    std::printf("reconstituted %s: %zu vertices, %zu triangles (%llu unmapped)\n", argv[2],
                face.vertices.size(), face.faces.size(), static_cast<unsigned long long>(r.unmapped));
    std::printf("template: %s\n", skinbank::pipeline::find_template().mesh.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
  return 0;
}

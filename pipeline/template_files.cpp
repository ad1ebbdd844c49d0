#include "pipeline/template_files.h"

#include <dlfcn.h>

#include <cstdlib>

#include "core/errors.h"

// A program built against an installed skinbank whose libraries are static holds this code itself, so
// the installation cannot be found relative to it: the package (skinbankConfig.cmake) compiles into
// such a program a definition naming the installation's share/skinbank. Weak, so that the build's own
// programs need none, and several definitions in one program are not an error.
extern "C" __attribute__((weak)) const char* const skinbank_installed_template_dir;

namespace skinbank::pipeline {
namespace fs = std::filesystem;

namespace {

std::optional<fs::path> env_path(const char* name) {
  if (const char* v = std::getenv(name); v && *v) return fs::path(v);
  return std::nullopt;
}

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// The file this code was loaded from: the executable, or the shared object (Python module) it is in.
fs::path loaded_from() {
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&installation_root), &info) != 0 && info.dli_fname &&
      *info.dli_fname) {
    std::error_code ec;
    fs::path p = fs::canonical(info.dli_fname, ec);
    if (!ec) return p;
  }
  std::error_code ec;
  return fs::read_symlink("/proc/self/exe", ec);
}

}  // namespace

fs::path installation_root() {
  const fs::path file = loaded_from();
  if (file.empty()) return {};
  // bin/skinbank, lib/libskinbank_*.so or lib/python3/dist-packages/skinbank*.so: a few levels up.
  fs::path dir = file.parent_path();
  for (int up = 0; up < 5 && !dir.empty(); ++up, dir = dir.parent_path()) {
    if (is_file(dir / "share" / "skinbank" / kTemplateMeshName)) return dir;
    if (dir == dir.root_path()) break;
  }
  return {};
}

std::vector<fs::path> template_search_path() {
  std::vector<fs::path> dirs;
  if (auto data = env_path("SKINBANK_DATA")) dirs.push_back(*data);
  if (fs::path root = installation_root(); !root.empty()) dirs.push_back(root / "share" / "skinbank");
  if (&skinbank_installed_template_dir != nullptr && skinbank_installed_template_dir != nullptr)
    dirs.emplace_back(skinbank_installed_template_dir);
#ifdef SKINBANK_DEFAULT_DATA
  dirs.emplace_back(SKINBANK_DEFAULT_DATA);
#endif
  return dirs;
}

TemplateFiles find_template(const std::optional<fs::path>& mesh, const std::optional<fs::path>& landmarks) {
  TemplateFiles t;
  if (mesh) {
    t.mesh = *mesh;
  } else if (auto env = env_path("SKINBANK_TEMPLATE")) {
    t.mesh = *env;
  } else {
    std::string looked;
    for (const fs::path& dir : template_search_path()) {
      looked += (looked.empty() ? "" : ", ") + (dir / kTemplateMeshName).string();
      if (is_file(dir / kTemplateMeshName)) {
        t.mesh = dir / kTemplateMeshName;
        break;
      }
    }
    if (t.mesh.empty())
      throw InvalidInput(
          std::string("no template mesh found (looked for ") +
          (looked.empty() ? std::string(kTemplateMeshName) : looked) +
          "); give one with `template` FILE, or set SKINBANK_TEMPLATE to the mesh or SKINBANK_DATA to "
          "the folder holding " +
          kTemplateMeshName + " and " + kTemplateLandmarksName);
  }
  if (!is_file(t.mesh))
    throw InvalidInput("template mesh " + t.mesh.string() + " does not exist" +
                       (mesh ? "" : " (from SKINBANK_TEMPLATE)"));
  if (landmarks) {
    t.landmarks = *landmarks;
  } else if (auto env = env_path("SKINBANK_TEMPLATE_LANDMARKS")) {
    t.landmarks = *env;
  } else {
    t.landmarks = t.mesh.parent_path() / kTemplateLandmarksName;
  }
  if (!is_file(t.landmarks))
    throw InvalidInput("template feature points " + t.landmarks.string() +
                       " do not exist; give them with `template_landmarks` FILE (CSV name,vertex)");
  return t;
}

}  // namespace skinbank::pipeline

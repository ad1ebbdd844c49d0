#pragma once
// Where the template mesh and its feature points are found. In this order: the files given (the
// command line's --template and --template-landmarks), $SKINBANK_TEMPLATE (the mesh; its feature
// points from $SKINBANK_TEMPLATE_LANDMARKS or canonical_face_landmarks.csv beside it), the folder
// $SKINBANK_DATA, share/skinbank of the installation this code runs from (found relative to the
// executable or the Python module, so a moved installation still finds it), and last the source
// tree's data folder configured at build time.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace skinbank::pipeline {

inline constexpr const char* kTemplateMeshName = "canonical_face_model.obj";
inline constexpr const char* kTemplateLandmarksName = "canonical_face_landmarks.csv";

struct TemplateFiles {
  std::filesystem::path mesh;       //!< template mesh (.obj, .ply, .stl)
  std::filesystem::path landmarks;  //!< its feature points, CSV name,vertex
};

//! The template files to use. `mesh` / `landmarks`: given explicitly (either may be absent).
//! \throw InvalidInput naming the files looked for and how to give one, when none is found.
TemplateFiles find_template(const std::optional<std::filesystem::path>& mesh = std::nullopt,
                            const std::optional<std::filesystem::path>& landmarks = std::nullopt);

//! The folders find_template looks in for canonical_face_model.obj, in order (after the explicit
//! files and $SKINBANK_TEMPLATE): $SKINBANK_DATA, the installation this code was loaded from, the
//! installation a program was built against (static libraries), the build's data folder.
std::vector<std::filesystem::path> template_search_path();

//! The root of the installation the calling code was loaded from (the folder holding bin/, lib/,
//! share/), when it is one: the nearest ancestor of the executable or library file with
//! share/skinbank in it. Empty otherwise.
std::filesystem::path installation_root();

}  // namespace skinbank::pipeline

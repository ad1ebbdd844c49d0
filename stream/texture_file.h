#pragma once
// The texture image a mesh file names, found beside it and put beside an output: outputs whose
// material library (OBJ) or `comment TextureFile` (PLY) names an image carry that image under the
// same file name in their own folder, so that MeshLab, Blender and Open3D find it.
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/errors.h"

namespace skinbank::stream {

//! A texture larger than this is refused: it is copied whole, and no face texture comes near it.
inline constexpr std::uint64_t kMaxTextureBytes = std::uint64_t(1) << 30;

//! How an output gets its texture image.
enum class TextureOutput {
  Copy,  //!< a copy of the image beside the output (default)
  Link,  //!< a symbolic link to the image where it was found
  None,  //!< no image: the output names none (its texture coordinates are still written)
};
//! "copy", "link" or "none". \throw InvalidInput for another name.
TextureOutput parse_texture_output(const std::string& text);

//! The image `name` (as a mesh file names it, relative to the file's folder unless absolute) of the
//! mesh file `mesh`, made absolute and normal.
std::filesystem::path texture_path(const std::filesystem::path& mesh, const std::string& name);

//! \throw FormatError naming `path` when it is missing, not a regular file (a directory, FIFO or
//! device: see require_regular_file) or larger than kMaxTextureBytes.
void check_texture_file(const std::filesystem::path& path);

//! Where an output at `output` puts the image named `name`: the output's folder and the name's last
//! component only, so that a name with folders (or "..") in it cannot place a file elsewhere.
std::filesystem::path texture_beside(const std::filesystem::path& output, const std::string& name);

//! Puts the image `source` (checked as by check_texture_file) at `target`, copied through
//! `<target>.partial` and renamed into place, or linked (a symbolic link to source's absolute path,
//! made under a temporary name and renamed into place). Nothing is done when `target` is `source`
//! itself (an output written beside its scan).
//! \throw FormatError naming the file that cannot be read or written.
void place_texture(const std::filesystem::path& source, const std::filesystem::path& target,
                   TextureOutput how);

}  // namespace skinbank::stream

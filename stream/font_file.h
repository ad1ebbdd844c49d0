#pragma once
// The font pictures' labels are set in: a TrueType file found on the system and read whole, for
// compute/render's Typeface (which reads no file itself).
#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/errors.h"

namespace skinbank::stream {

//! $SKINBANK_FONT when set, else DejaVu Sans as Debian's fonts-dejavu-core installs it
//! (/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf); empty when neither names a file.
std::filesystem::path default_font_path();

//! The bytes of a font file. \throw FormatError naming it when it is not a regular file, larger than
//! 64 MiB or unreadable.
std::vector<std::uint8_t> read_font_file(const std::filesystem::path& path);

}  // namespace skinbank::stream

#pragma once
// Files a mesh file names beside itself (an OBJ's material library): read only when they are what a
// scan's companion can be, so that a hostile or mistaken name neither hangs the reader (a FIFO), nor
// reads without end (/dev/zero), nor pulls in a file from elsewhere (/etc/shadow, /proc/self/environ).
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>

namespace skinbank::stream {

//! Largest side file read (a material library is a few lines per material).
inline constexpr std::size_t kMaxSideFileBytes = std::size_t(1) << 20;

//! The bytes of `name` (as the mesh file wrote it) resolved against the folder of `mesh`, when the
//! file it resolves to (symbolic links followed) is inside that folder, is a regular file and holds at
//! most `max_bytes`. Otherwise nothing, with `why` set to the reason ("not beside the scan", "not a
//! regular file (a FIFO)", "larger than 1048576 bytes", "no such file", ...).
std::optional<std::string> read_side_file(const std::filesystem::path& mesh, const std::string& name,
                                          std::string& why, std::size_t max_bytes = kMaxSideFileBytes);

}  // namespace skinbank::stream

#pragma once
// Output paths that must not name an input: a command collects the files it reads (the bank, scans,
// landmark files, manifests) and checks every path it will write against them before any work, so a
// mistyped -o, --landmarks-out or manifest output can never replace what it reads. Two paths are the
// same file when their resolved paths agree (symlinks and "..", for outputs that do not exist yet
// too) or when they name the same device and inode (hard links, bind mounts).
#include <sys/types.h>

#include <filesystem>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace skinbank::stream {

class InputFiles {
 public:
  InputFiles() = default;
  //! add() for each (path, what).
  InputFiles(std::initializer_list<std::pair<std::filesystem::path, std::string>> inputs);

  //! Records an input the command reads. A path that does not exist (yet) is recorded by its resolved
  //! name only. `what` names it in messages ("bank", "scan").
  void add(const std::filesystem::path& input, const std::string& what);

  //! The input that `output` (or the "<output>.partial" file its writer makes) would overwrite, or
  //! nullptr. Files written next to an input under another name are fine.
  const std::filesystem::path* overwritten_by(const std::filesystem::path& output) const;

  //! \throw InvalidInput "<output>: <option> names the <what> <input>; refusing to overwrite an input"
  //!        when overwritten_by(output) finds one.
  void check_output(const std::filesystem::path& output, const std::string& option) const;

 private:
  struct Entry {
    std::filesystem::path path, resolved;
    std::string what;
    bool exists = false;
    dev_t dev = 0;
    ino_t ino = 0;
  };
  const Entry* find(const std::filesystem::path& output) const;
  std::vector<Entry> inputs_;
};

//! `path` resolved against `dir` (kept as given when absolute) when it stays inside `dir` after
//! resolving "..", symlinks of the existing part and an absolute path.
//! \throw InvalidInput "<path>: resolves outside the output folder <dir>" otherwise.
std::filesystem::path path_inside(const std::filesystem::path& dir, const std::filesystem::path& path);

//! \throw FormatError "<path>: not a regular file (a directory | a FIFO | a device | ...)" or
//! "<path>: no such file" before anything opens it: opening a FIFO without a writer blocks, and a
//! device such as /dev/zero never ends.
void require_regular_file(const std::filesystem::path& path);

}  // namespace skinbank::stream

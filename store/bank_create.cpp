// Bank creation (store/bank.h): a new bank file, made under a temporary name and linked into place.
#include "store/bank.h"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <set>
#include <string_view>
#include <type_traits>

#include "store/detail/bank_rows.h"

namespace skinbank::store {

using namespace detail;

Bank Bank::create(const std::filesystem::path& path, const TemplateRecord& tmpl) {
  return create(path, tmpl, WriteLock::acquire(path));
}

std::filesystem::path Bank::creating_path(const std::filesystem::path& path) {
  return path.string() + ".creating." + std::to_string(::getpid());
}

Bank Bank::create(const std::filesystem::path& path, const TemplateRecord& tmpl, WriteLock write_lock) {
  silence_hdf5_errors();
  const std::string name = path.string();
  validate_template(tmpl, name);
  std::error_code ec;
  if (!write_lock.impl_ || write_lock.impl_->bank != path)
    throw InvalidInput("bank " + name + ": the write lock given was taken for another bank");
  WriterLock lock = std::move(write_lock.impl_->lock);
  if (!is_new(path)) throw StoreError("bank " + name + " already exists");
  const bool replace_empty = std::filesystem::exists(path, ec);

  // Built under a temporary name and renamed into place, so a crash never leaves a half-made bank
  // under the real name.
  const std::filesystem::path temporary = creating_path(path);
  std::filesystem::remove(temporary, ec);
  try {
    const Where where{name, "/"};
    PlistHandle fapl = writer_fapl(where);
    FileHandle file(H5Fcreate(temporary.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get()), where,
                    "create bank");
    const hid_t root = file.get();
    write_string_attribute(root, "format", kFormatName, where);
    write_scalar_attribute<std::int32_t>(root, "layout_version", kLayoutVersion, where);
    write_string_attribute(root, "tool_version", SKINBANK_VERSION, where);
    write_string_attribute(root, "created_utc", utc_now_iso8601(), where);

    const Where tw{name, "/template"};
    GroupHandle group = create_group(root, "template", tw);
    write_string_attribute(group.get(), "source", tmpl.source, tw);
    write_whole<float>(group.get(), "vertices", floats(tmpl.mesh.vertices), tmpl.mesh.vertices.size(), 3,
                       {name, "/template/vertices"});
    write_whole<std::uint32_t>(group.get(), "faces", indices(tmpl.mesh.faces), tmpl.mesh.faces.size(), 3,
                               {name, "/template/faces"});
    write_string_dataset(group.get(), "landmark_names", tmpl.landmark_names,
                         {name, "/template/landmark_names"});
    write_whole<std::uint32_t>(group.get(), "landmark_vertices", tmpl.landmark_vertices.data(),
                               tmpl.landmark_vertices.size(), 1, {name, "/template/landmark_vertices"});
    if (!tmpl.mouth_closure.empty())
      write_whole<std::uint32_t>(group.get(), "mouth_closure", tmpl.mouth_closure.data(),
                                 tmpl.mouth_closure.size(), 1, {name, "/template/mouth_closure"});
    group.reset();
    create_group(root, "subjects", {name, "/subjects"});
    create_group(root, "staging", {name, "/staging"});
    file.close(where, "finish writing");

    const int fd = ::open(temporary.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0 || ::fsync(fd) != 0) {
      if (fd >= 0) ::close(fd);
      throw StoreError("bank " + name + ": cannot fsync " + temporary.string() + ": " + std::strerror(errno));
    }
    ::close(fd);
    // link() refuses to replace an existing file, unlike rename(); an empty file (checked under the
    // lock) is replaced.
    if (replace_empty) {
      if (::rename(temporary.c_str(), path.c_str()) != 0)
        throw StoreError("bank " + name + ": cannot move " + temporary.string() +
                         " into place: " + std::strerror(errno));
    } else if (::link(temporary.c_str(), path.c_str()) != 0) {
      const int err = errno;
      if (err == EEXIST) throw StoreError("bank " + name + " already exists");
      if (::rename(temporary.c_str(), path.c_str()) != 0)
        throw StoreError("bank " + name + ": cannot move " + temporary.string() +
                         " into place: " + std::strerror(errno));
    }
    std::filesystem::remove(temporary, ec);
  } catch (...) {
    std::filesystem::remove(temporary, ec);
    throw;
  }
  return Bank(std::make_unique<Impl>(Impl{open_file(path, OpenMode::ReadWrite, std::move(lock))}));
}

Bank Bank::open_or_create(const std::filesystem::path& path, const TemplateRecord& tmpl) {
  if (!is_new(path)) return open(path, OpenMode::ReadWrite);
  return create(path, tmpl);
}

bool Bank::is_new(const std::filesystem::path& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return errno == ENOENT;
  return S_ISREG(st.st_mode) && st.st_size == 0;
}

}  // namespace skinbank::store

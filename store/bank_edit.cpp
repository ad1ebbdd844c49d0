// Editing a bank's subjects (store/bank.h): rename, copy or link subjects of another bank in, and
// compact the file. Each change reaches the file by the same flushes as a commit (docs/bank-format.md,
// "Crash safety"); compact builds a new file and renames it over the old one.
#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "store/detail/bank_rows.h"
#include "store/verify.h"

namespace skinbank::store {

using namespace detail;

namespace {

void require_writable(const OpenBank& b, const std::string& what) {
  if (b.mode != OpenMode::ReadWrite)
    throw StoreError("bank " + b.name + " is open read-only; cannot " + what);
}

//! Refuses a subject that cannot come in from `other`: absent there, present here, or another template.
void check_incoming(const Bank& self, const OpenBank& b, const Bank& other, const std::string& id,
                    bool replace = false) {
  require_writable(b, "merge subject '" + id + "'");
  require_valid_id(id, b.name);
  if (!other.contains(id))
    throw StoreError(other.path().string() + ": subject '" + id + "' not found in the bank");
  if (!replace && self.contains(id)) throw StoreError("subject '" + id + "' already exists in " + b.name);
  if (!self.same_template(other))
    throw StoreError("bank " + other.path().string() + " has another template than " + b.name +
                     "; its subjects cannot be merged");
}

void fsync_path(const std::filesystem::path& path, const std::string& bank) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::fsync(fd) != 0) {
    const int err = errno;
    if (fd >= 0) ::close(fd);
    throw StoreError("bank " + bank + ": cannot fsync " + path.string() + ": " + std::strerror(err));
  }
  ::close(fd);
}

//! File access of the compacted copy: the bank's format, HDF5's default (evicting) metadata cache,
//! since the copy needs no crash safety of its own (it is renamed into place only when complete).
PlistHandle compact_fapl(const Where& where) {
  PlistHandle fapl = reader_fapl(where);
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), where, "prepare to create");
  return fapl;
}

}  // namespace

namespace detail {

std::uint64_t copy_bytes(hid_t loc, const std::string& path, const Where& where) {
  struct Sum {
    std::uint64_t bytes = 0;
  } sum;
  auto visit = [](hid_t object, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    Sum& s = *static_cast<Sum*>(data);
    s.bytes += 16384;  // object header, its continuation blocks, the link in its parent
    if (info->type == H5O_TYPE_DATASET) {
      const hid_t ds = H5Dopen2(object, name, H5P_DEFAULT);
      if (ds < 0) return -1;
      s.bytes += H5Dget_storage_size(ds) + 65536;  // chunk index
      H5Dclose(ds);
    }
    return 0;
  };
  PlistHandle lapl = link_access(loc, where);
  const hid_t object = H5Oopen(loc, path.c_str(), lapl.get());
  if (object < 0) fail(where, "open");
  const herr_t status = H5Ovisit2(object, H5_INDEX_NAME, H5_ITER_NATIVE, visit, &sum, H5O_INFO_BASIC);
  H5Oclose(object);
  check(status, where, "measure");
  return sum.bytes;
}

namespace {

void copy_attributes(hid_t from, hid_t to, const Where& where) {
  struct Context {
    hid_t to;
    const Where* where;
  } context{to, &where};
  auto copy = [](hid_t object, const char* name, const H5A_info_t*, void* data) -> herr_t {
    const Context& c = *static_cast<Context*>(data);
    const hid_t attr = H5Aopen(object, name, H5P_DEFAULT);
    if (attr < 0) return -1;
    AttributeHandle a(attr, *c.where, "copy an attribute of");
    TypeHandle type(H5Aget_type(a.get()), *c.where, "copy an attribute of");
    TypeHandle memory(H5Tget_native_type(type.get(), H5T_DIR_DEFAULT), *c.where, "copy an attribute of");
    DataspaceHandle space(H5Aget_space(a.get()), *c.where, "copy an attribute of");
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (n < 0) return -1;
    std::vector<unsigned char> buffer(std::size_t(std::max<hssize_t>(n, 1)) * H5Tget_size(memory.get()));
    if (H5Aread(a.get(), memory.get(), buffer.data()) < 0) return -1;
    const bool vlen = H5Tdetect_class(memory.get(), H5T_VLEN) > 0 ||
                      (H5Tget_class(memory.get()) == H5T_STRING && H5Tis_variable_str(memory.get()) > 0);
    herr_t status = -1;
    const hid_t made = H5Acreate2(c.to, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT);
    if (made >= 0) {
      status = H5Awrite(made, memory.get(), buffer.data());
      H5Aclose(made);
    }
    if (vlen) H5Dvlen_reclaim(memory.get(), space.get(), H5P_DEFAULT, buffer.data());
    return status < 0 ? -1 : 0;
  };
  hsize_t index = 0;
  check(H5Aiterate2(from, H5_INDEX_NAME, H5_ITER_INC, &index, copy, &context), where,
        "copy the attributes of");
}

void copy_dataset(hid_t source, hid_t parent, const std::string& name, const Where& where) {
  TypeHandle type(H5Dget_type(source), where, "copy");
  DataspaceHandle space(H5Dget_space(source), where, "copy");
  PlistHandle dcpl(H5Dget_create_plist(source), where, "copy");
  DatasetHandle target(
      H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), where,
      "copy");
  if (H5Pget_layout(dcpl.get()) == H5D_CHUNKED) {
    hsize_t chunks = 0;
    check(H5Dget_num_chunks(source, space.get(), &chunks), where, "list the chunks of");
    std::vector<unsigned char> bytes;
    for (hsize_t i = 0; i < chunks; ++i) {
      hsize_t offset[H5S_MAX_RANK] = {};
      unsigned mask = 0;
      haddr_t address = 0;
      hsize_t size = 0;
      check(H5Dget_chunk_info(source, space.get(), i, offset, &mask, &address, &size), where,
            "copy a chunk of");
      bytes.resize(std::size_t(size));
      std::uint32_t read_mask = 0;
      check(H5Dread_chunk(source, H5P_DEFAULT, offset, &read_mask, bytes.data()), where, "copy a chunk of");
      check(H5Dwrite_chunk(target.get(), H5P_DEFAULT, read_mask, offset, bytes.size(), bytes.data()), where,
            "copy a chunk of");
    }
  } else {
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (n > 0) {
      TypeHandle memory(H5Tget_native_type(type.get(), H5T_DIR_DEFAULT), where, "copy");
      std::vector<unsigned char> buffer(std::size_t(n) * H5Tget_size(memory.get()));
      check(H5Dread(source, memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()), where, "copy");
      const bool vlen = H5Tdetect_class(memory.get(), H5T_VLEN) > 0 ||
                        (H5Tget_class(memory.get()) == H5T_STRING && H5Tis_variable_str(memory.get()) > 0);
      const herr_t status =
          H5Dwrite(target.get(), memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data());
      if (vlen) H5Dvlen_reclaim(memory.get(), space.get(), H5P_DEFAULT, buffer.data());
      check(status, where, "copy");
    }
  }
  copy_attributes(source, target.get(), where);
}

void copy_group(hid_t source, hid_t target, const Where& where) {
  copy_attributes(source, target, where);
  for (const std::string& name : link_names(source, where)) {
    H5L_info_t info{};
    check(H5Lget_info(source, name.c_str(), &info, H5P_DEFAULT), where, "copy");
    if (info.type != H5L_TYPE_HARD) {
      // External and soft links stay links.
      std::vector<char> value(info.u.val_size + 1, '\0');
      check(H5Lget_val(source, name.c_str(), value.data(), value.size(), H5P_DEFAULT), where,
            "copy a link of");
      if (info.type == H5L_TYPE_SOFT) {
        check(H5Lcreate_soft(value.data(), target, name.c_str(), H5P_DEFAULT, H5P_DEFAULT), where,
              "copy a link of");
      } else {
        unsigned flags = 0;
        const char *file = nullptr, *object = nullptr;
        check(H5Lunpack_elink_val(value.data(), info.u.val_size, &flags, &file, &object), where,
              "copy a link of");
        check(H5Lcreate_external(file, object, target, name.c_str(), H5P_DEFAULT, H5P_DEFAULT), where,
              "copy a link of");
      }
      continue;
    }
    H5O_info_t object{};
    check(H5Oget_info_by_name2(source, name.c_str(), &object, H5O_INFO_BASIC, H5P_DEFAULT), where, "copy");
    if (object.type == H5O_TYPE_GROUP) {
      GroupHandle from(H5Gopen2(source, name.c_str(), H5P_DEFAULT), where, "copy");
      GroupHandle to = create_group(target, name, where);
      copy_group(from.get(), to.get(), where);
    } else if (object.type == H5O_TYPE_DATASET) {
      DatasetHandle from(H5Dopen2(source, name.c_str(), H5P_DEFAULT), where, "copy");
      copy_dataset(from.get(), target, name, where);
    } else {
      throw StoreError(where.file + ": " + where.object + "/" + name + " is neither a group nor a dataset");
    }
  }
}

}  // namespace

void copy_object(hid_t from, const std::string& from_path, hid_t to, const std::string& to_path,
                 const Where& where) {
  PlistHandle lapl = link_access(from, where);
  H5O_info_t object{};
  check(H5Oget_info_by_name2(from, from_path.c_str(), &object, H5O_INFO_BASIC, lapl.get()), where, "copy");
  if (object.type == H5O_TYPE_GROUP) {
    GroupHandle source(H5Gopen2(from, from_path.c_str(), lapl.get()), where, "copy");
    GroupHandle target = create_group(to, to_path, where);
    copy_group(source.get(), target.get(), where);
  } else {
    throw StoreError(where.file + ": " + where.object + " is not a group; cannot copy it");
  }
}

}  // namespace detail

bool threads_may_write_banks() {
  hbool_t safe = false;
  return H5is_library_threadsafe(&safe) >= 0 && safe;
}

bool Bank::same_template(const Bank& other) const {
  return detail::same_template(read_template(), other.read_template());
}

std::optional<SubjectLink> Bank::link_of(const std::string& id) const {
  silence_hdf5_errors();
  require_valid_id(id, impl_->bank->name);
  return subject_link(*impl_->bank, id);
}

std::string Bank::link_problem(const std::string& id) const {
  const std::optional<SubjectLink> link = link_of(id);
  return link ? linked_bank_problem(*impl_->bank, *link) : std::string();
}

namespace {

//! Whether the subject groups at a and b are two groups holding the same objects (with b's id
//! attribute checked too: b made by a rename of a that was killed before it removed a).
bool same_children(hid_t file, const std::string& a, const std::string& b, const Where& where) {
  GroupHandle ga = open_group(file, a, where), gb = open_group(file, b, where);
  const std::vector<std::string> names = link_names(ga.get(), where);
  if (names.empty() || names != link_names(gb.get(), where)) return false;
  H5O_info_t ia{}, ib{};
  if (H5Oget_info2(ga.get(), &ia, H5O_INFO_BASIC) < 0 || H5Oget_info2(gb.get(), &ib, H5O_INFO_BASIC) < 0 ||
      ia.addr == ib.addr) {
    H5Eclear2(H5E_DEFAULT);
    return false;
  }
  for (const std::string& name : names) {
    H5O_info_t x{}, y{};
    if (H5Oget_info_by_name2(ga.get(), name.c_str(), &x, H5O_INFO_BASIC, H5P_DEFAULT) < 0 ||
        H5Oget_info_by_name2(gb.get(), name.c_str(), &y, H5O_INFO_BASIC, H5P_DEFAULT) < 0) {
      H5Eclear2(H5E_DEFAULT);
      return false;
    }
    if (x.fileno != y.fileno || x.addr != y.addr) return false;
  }
  return true;
}

}  // namespace

void Bank::rename(const std::string& from, const std::string& to) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  require_writable(b, "rename '" + from + "'");
  if (!subject_name_characters(from)) require_valid_id(from, b.name);  // ".." of an older bank may go
  require_valid_id(to, b.name);
  if (const std::optional<SubjectLink> link = subject_link(b, from))
    throw StoreError(b.name + ": subject '" + from + "' is a link into " + link->resolved.string() +
                     "; rename it there, or copy it in first (a merge with `copy`)");
  const hid_t file = b.file.get();
  const std::string source = subject_path(from), target = subject_path(to);
  const Where where = b.at(source);
  const bool resumed = link_exists(file, target, b.at(target));
  if (resumed && !(same_children(file, source, target, where) &&
                   read_string_attribute(open_subject_group(b, to).get(), "id", b.at(target)) == to))
    throw StoreError("subject '" + to + "' already exists in " + b.name);
  try {
    if (!resumed) {
      // A copy of the subject under /staging, its id attribute changed there, then moved to the new id
      // while the old id is removed, in one flush, as a commit links a subject. The copy is new
      // objects only: giving the old objects a second name (hard links) would rewrite their object
      // headers (their link counts), and a kill during that flush could tear a subject the bank
      // already held. The data is copied (compact gives the old space back).
      const std::string staged = "/staging/" + to + "." + std::to_string(::getpid()) + ".rename";
      b.reserve(copy_bytes(file, source, where), staged);
      copy_object(file, source, file, staged, where);
      {
        GroupHandle renamed = open_group(file, staged, b.at(staged));
        SubjectInfo info = read_info(renamed.get(), b.at(staged));
        info.id = to;
        write_info(renamed.get(), info, b.at(staged));
        write_string_attribute(renamed.get(), kAttributesChecksum,
                               attributes_checksum(renamed.get(), b.at(staged)), b.at(staged));
      }
      b.flush_durable(staged);  // linked nowhere a reader looks; the next writer removes it if killed
      check(H5Lmove(file, staged.c_str(), file, target.c_str(), H5P_DEFAULT, H5P_DEFAULT), b.at(target),
            "link under the new id");
    }
    // Resumed: an earlier version's rename, killed between its flushes, left both ids on the same objects.
    check(H5Ldelete(file, source.c_str(), H5P_DEFAULT), where, "remove the old id");
    b.flush_durable(source);
  } catch (...) {
    b.seal();  // a failed write: the bank stays as of its last flush (OpenBank::seal)
    throw;
  }
}

void Bank::copy_subject(const Bank& other, const std::string& id, bool replace) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  check_incoming(*this, b, other, id, replace);
  const hid_t file = b.file.get();
  const std::string object = subject_path(id);
  const std::string prefix = "/staging/" + id + "." + std::to_string(::getpid());
  const std::string staged = prefix + ".copy", aside = prefix + ".old";
  try {
    // Into /staging first, where an interrupted copy is a leftover the next writer removes.
    b.reserve(copy_bytes(other.impl_->bank->file.get(), object, other.impl_->bank->at(object)), staged);
    copy_object(other.impl_->bank->file.get(), object, file, staged, b.at(object));
    b.flush_durable(staged);
    // Then linked as a commit links (SubjectWriter::commit): an old subject is moved aside, not deleted,
    // until the new one is in place.
    const bool had_old = link_exists(file, object, b.at(object));
    if (had_old)
      check(H5Lmove(file, object.c_str(), file, aside.c_str(), H5P_DEFAULT, H5P_DEFAULT), b.at(object),
            "move aside the subject being replaced");
    check(H5Lmove(file, staged.c_str(), file, object.c_str(), H5P_DEFAULT, H5P_DEFAULT), b.at(object),
          "link the copied subject at");
    if (had_old)
      check(H5Ldelete(file, aside.c_str(), H5P_DEFAULT), b.at(aside), "remove the replaced subject at");
    b.flush_durable(object);
  } catch (...) {
    b.seal();
    throw;
  }
}

void Bank::link_subject(const Bank& other, const std::string& id) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  check_incoming(*this, b, other, id);
  std::error_code ec;
  const std::filesystem::path here = std::filesystem::weakly_canonical(b.path, ec);
  const std::filesystem::path there = std::filesystem::weakly_canonical(other.path(), ec);
  if (here == there) throw StoreError("bank " + b.name + ": cannot link a bank's subject into itself");
  if (const std::optional<SubjectLink> link = other.link_of(id))
    throw StoreError(other.path().string() + ": subject '" + id + "' is itself a link into " +
                     link->resolved.string() + "; link from that bank instead");
  const std::filesystem::path relative = there.lexically_relative(here.parent_path());
  const std::string stored = relative.empty() ? there.string() : relative.string();
  const std::string object = subject_path(id);
  try {
    check(H5Lcreate_external(stored.c_str(), object.c_str(), b.file.get(), object.c_str(), H5P_DEFAULT,
                             H5P_DEFAULT),
          b.at(object), "link");
    b.flush_durable(object);
  } catch (...) {
    b.seal();
    throw;
  }
}

namespace {

//! Takes the bank's writer lock for the whole compact (opening for writing also removes /staging
//! leftovers) and removes the new files an earlier compact, killed before its rename, left.
WriterLock lock_for_compact(const std::filesystem::path& path) {
  WriterLock lock;
  {
    std::shared_ptr<OpenBank> writable = open_file(path, OpenMode::ReadWrite, WriterLock{});
    lock = std::move(writable->lock);
  }
  std::error_code ec;
  const std::string stale_prefix = path.filename().string() + ".compacting.";
  for (const auto& entry :
       std::filesystem::directory_iterator(path.parent_path().empty() ? "." : path.parent_path(), ec))
    if (entry.path().filename().string().starts_with(stale_prefix)) std::filesystem::remove(entry.path(), ec);
  return lock;
}

//! The compacted copy, created with room for the whole old file first (H5Ocopy must not meet a full
//! disk or a file size limit).
FileHandle create_compacted(const std::filesystem::path& temporary, std::uint64_t bytes,
                            const std::string& name) {
  const Where where{temporary.string(), "/"};
  PlistHandle fapl = compact_fapl(where);
  FileHandle out(H5Fcreate(temporary.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get()), where,
                 "create the compacted copy of the bank");
  void* handle = nullptr;
  check(H5Fget_vfd_handle(out.get(), H5P_DEFAULT, &handle), where, "prepare to write");
  const int err = handle ? ::posix_fallocate(*static_cast<int*>(handle), 0, off_t(bytes + kFlushSlack)) : 0;
  if (err != 0 && err != EOPNOTSUPP && err != EINVAL)
    throw StoreError("bank " + name + ": cannot write the compacted copy " + temporary.string() + ": " +
                     std::strerror(err) + " (the bank is unchanged)");
  return out;
}

//! The root attributes, the template and the empty groups of a bank, copied from `from`.
void copy_bank_frame(hid_t from, hid_t to, const OpenBank& source, const std::string& out_name) {
  const Where where{source.name, "/"};
  write_string_attribute(to, "format", read_string_attribute(from, "format", where), where);
  write_scalar_attribute<std::int32_t>(
      to, "layout_version", read_scalar_attribute<std::int32_t>(from, "layout_version", where), where);
  write_string_attribute(to, "tool_version", read_string_attribute(from, "tool_version", where), where);
  write_string_attribute(to, "created_utc", read_string_attribute(from, "created_utc", where), where);
  copy_object(from, "/template", to, "/template", source.at("/template"));
  create_group(to, "subjects", {out_name, "/subjects"});
  create_group(to, "staging", {out_name, "/staging"});
}

//! The new file must hold what the old one did and pass verify_bank before it replaces it.
void check_compacted(const std::filesystem::path& temporary, std::size_t subjects, const std::string& name) {
  fsync_path(temporary, name);
  const VerifyReport report = verify_bank(temporary);
  if (!report.ok())
    throw StoreError("bank " + name + ": the compacted copy failed verification (the bank is unchanged): " +
                     format_problem(report.problems.front()));
  if (report.subjects != subjects)
    throw StoreError("bank " + name + ": the compacted copy holds " + std::to_string(report.subjects) +
                     " subjects, not " + std::to_string(subjects) + " (the bank is unchanged)");
}

//! Every subject of the source, copied as it is (links stay links) into the open compacted copy, in
//! the order Bank::list gives.
void copy_subjects(const OpenBank& source, hid_t to, const std::string& out_name,
                   const std::function<void(const std::string& id)>& on_subject, CompactResult& result) {
  GroupHandle subjects = open_group(source.file.get(), "subjects", source.at("/subjects"));
  std::vector<std::string> ids = link_names(subjects.get(), source.at("/subjects"));
  std::sort(ids.begin(), ids.end());
  for (const std::string& id : ids) {
    if (on_subject) on_subject(id);
    const std::string object = subject_path(id);
    if (const std::optional<SubjectLink> link = subject_link(source, id)) {
      check(H5Lcreate_external(link->file.c_str(), object.c_str(), to, object.c_str(), H5P_DEFAULT,
                               H5P_DEFAULT),
            {out_name, object}, "link");
      ++result.linked;
    } else {
      copy_object(source.file.get(), object, to, object, source.at(object));
    }
    ++result.subjects;
  }
}

}  // namespace

CompactResult Bank::compact(const std::filesystem::path& given,
                            const std::function<void(const std::string& id)>& on_subject) {
  silence_hdf5_errors();
  const std::string name = given.string();
  // The new file replaces the file the name resolves to: a symbolic link to the bank stays one.
  const std::filesystem::path path = real_path(given);
  CompactResult result;
  std::error_code ec;
  result.bytes_before = std::filesystem::file_size(path, ec);
  // The lock is kept on its own while the bank is read through a read-only handle.
  const WriterLock lock = lock_for_compact(path);
  const std::filesystem::path temporary = compacting_path(path);
  try {
    const std::shared_ptr<OpenBank> source = open_file(path, OpenMode::ReadOnly, WriterLock{});
    {
      FileHandle out = create_compacted(temporary, result.bytes_before, name);
      copy_bank_frame(source->file.get(), out.get(), *source, temporary.string());
      copy_subjects(*source, out.get(), temporary.string(), on_subject, result);
      out.close({temporary.string(), "/"}, "finish writing");
    }
    check_compacted(temporary, result.subjects, name);
    if (::rename(temporary.c_str(), path.c_str()) != 0)
      throw StoreError("bank " + name + ": cannot move " + temporary.string() +
                       " into place: " + std::strerror(errno));
  } catch (...) {
    std::filesystem::remove(temporary, ec);
    throw;
  }
  fsync_path(path.parent_path().empty() ? "." : path.parent_path(), name);  // the rename itself
  result.bytes_after = std::filesystem::file_size(path, ec);
  return result;
}

std::filesystem::path Bank::compacting_path(const std::filesystem::path& given) {
  return real_path(given).string() + ".compacting." + std::to_string(::getpid());
}

}  // namespace skinbank::store

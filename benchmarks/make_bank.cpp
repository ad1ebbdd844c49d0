// make_bank: a large benchmark bank from a small real one.
//
//   make_bank SOURCE.h5 -o DIR [--subjects N] [--shards S]
//
// Writes DIR/bank_N.h5, one file of N subjects, and DIR/index_N.h5, an index bank of N external links
// into S shard banks DIR/shards_N/shard_K.h5 (what `merge` makes of a sharded build). Subject k is a
// copy of one of SOURCE's subjects under the id "<source id>-<k, 6 digits>": shard K (subjects
// [K N / S, (K + 1) N / S)) copies SOURCE's subject K mod (its subject count), and the one file gives
// subject k the same source as the index does. Per output file, the first copy of a source subject
// holds its data (read and written chunk by chunk, as a merge with `copy` does); the later copies
// are groups of their own (attributes with their id and checksum) whose datasets are HDF5 hard
// links to the first copy's, so that 10,000 subjects cost their metadata, not 10,000 scans' bytes.
// A generated bank is for measuring: removing or renaming in it works, but `compact` would write
// every copy's data out in full.
//
// Each file is built under a temporary name and renamed into place when complete; the output folder
// is made if needed. The same inputs give the same subjects, ids and data.
#include <hdf5.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "store/bank.h"
#include "store/detail/attributes.h"
#include "store/detail/bank_internal.h"

namespace {

using namespace skinbank;
using namespace skinbank::store::detail;

std::string padded(std::size_t k) {
  char text[24];
  std::snprintf(text, sizeof text, "%06zu", k);
  return text;
}

//! Which of the source's subjects subject k copies: the one of its shard.
std::size_t source_of(std::size_t k, std::size_t subjects, std::size_t shards, std::size_t sources) {
  return (k * shards / subjects) % sources;
}

//! Appends copies of the source subjects to an open bank file (raw HDF5; the bank's own writers
//! stage every subject and flush twice, which for 10,000 subjects would be 20,000 fsyncs).
class Copier {
 public:
  Copier(hid_t source, hid_t target, std::string name)
      : source_(source), target_(target), name_(std::move(name)) {}

  void copy(const std::string& from, const std::string& to) {
    const Where where{name_, subject_path(to)};
    const auto first = first_copy_.find(from);
    if (first == first_copy_.end()) {
      copy_object(source_, subject_path(from), target_, subject_path(to), where);
      first_copy_.emplace(from, to);
      set_id(to, where);
      return;
    }
    GroupHandle original = open_group(target_, subject_path(first->second), where);
    GroupHandle group = create_group(target_, subject_path(to), where);
    for (const std::string& child : link_names(original.get(), where))
      check(
          H5Lcreate_hard(original.get(), child.c_str(), group.get(), child.c_str(), H5P_DEFAULT, H5P_DEFAULT),
          where, "link a dataset into");
    skinbank::store::SubjectInfo info = read_info(original.get(), where);
    info.id = to;
    write_info(group.get(), info, where);
    write_string_attribute(group.get(), kAttributesChecksum, attributes_checksum(group.get(), where), where);
  }

 private:
  void set_id(const std::string& id, const Where& where) {
    GroupHandle group = open_group(target_, subject_path(id), where);
    skinbank::store::SubjectInfo info = read_info(group.get(), where);
    info.id = id;
    write_info(group.get(), info, where);
    write_string_attribute(group.get(), kAttributesChecksum, attributes_checksum(group.get(), where), where);
  }

  hid_t source_, target_;
  std::string name_;
  std::map<std::string, std::string> first_copy_;  // source id -> its first copy here
};

//! An empty bank at `path` with the source's template (Bank::create), then opened raw for the copies.
FileHandle create_bank(const std::filesystem::path& path, const store::TemplateRecord& tmpl) {
  std::filesystem::remove(path);    // what a killed run left
  store::Bank::create(path, tmpl);  // closed again at once: its lock is released
  std::filesystem::remove(store::WriteLock::lock_file(path));
  const Where where{path.string(), "/"};
  PlistHandle fapl = reader_fapl(where);
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), where, "prepare to open");
  return FileHandle(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()), where, "open");
}

FileHandle open_source(const std::filesystem::path& path) {
  const Where where{path.string(), "/"};
  PlistHandle fapl = reader_fapl(where);
  return FileHandle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), where, "open");
}

std::filesystem::path partial(const std::filesystem::path& path) { return path.string() + ".partial"; }

void finish(FileHandle& file, const std::filesystem::path& path) {
  file.close({path.string(), "/"}, "finish writing");
  std::filesystem::rename(partial(path), path);
}

struct Plan {
  std::filesystem::path source;
  std::vector<std::string> source_ids;
  store::TemplateRecord tmpl;
  std::size_t subjects = 0, shards = 0;
  std::string id(std::size_t k) const {
    return source_ids[source_of(k, subjects, shards, source_ids.size())] + "-" + padded(k);
  }
  const std::string& source_id(std::size_t k) const {
    return source_ids[source_of(k, subjects, shards, source_ids.size())];
  }
};

void write_one_file(const Plan& plan, const std::filesystem::path& path) {
  FileHandle source = open_source(plan.source);
  FileHandle out = create_bank(partial(path), plan.tmpl);
  Copier copier(source.get(), out.get(), path.string());
  for (std::size_t k = 0; k < plan.subjects; ++k) copier.copy(plan.source_id(k), plan.id(k));
  finish(out, path);
}

void write_sharded(const Plan& plan, const std::filesystem::path& index_path,
                   const std::filesystem::path& shard_dir) {
  std::filesystem::create_directories(shard_dir);
  FileHandle source = open_source(plan.source);
  FileHandle index = create_bank(partial(index_path), plan.tmpl);
  for (std::size_t s = 0; s < plan.shards; ++s) {
    const std::filesystem::path shard = shard_dir / ("shard_" + padded(s) + ".h5");
    const std::string relative = (shard_dir.filename() / shard.filename()).string();
    FileHandle out = create_bank(partial(shard), plan.tmpl);
    Copier copier(source.get(), out.get(), shard.string());
    for (std::size_t k = s * plan.subjects / plan.shards; k < (s + 1) * plan.subjects / plan.shards; ++k) {
      copier.copy(plan.source_id(k), plan.id(k));
      const std::string object = subject_path(plan.id(k));
      check(H5Lcreate_external(relative.c_str(), object.c_str(), index.get(), object.c_str(), H5P_DEFAULT,
                               H5P_DEFAULT),
            {index_path.string(), object}, "link");
    }
    finish(out, shard);
  }
  finish(index, index_path);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"make_bank: a bank of many subjects (copies of a real bank's) in one file and sharded"};
  Plan plan;
  std::filesystem::path dir;
  plan.subjects = 10000;
  plan.shards = 100;
  app.add_option("source", plan.source, "bank whose subjects are copied")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("-o,--output", dir, "folder to write bank_N.h5, index_N.h5 and shards_N/ into")->required();
  app.add_option("--subjects", plan.subjects, "subjects per bank")->check(CLI::Range(1, 1000000));
  app.add_option("--shards", plan.shards, "shards of the index bank")->check(CLI::Range(1, 10000));
  CLI11_PARSE(app, argc, argv);
  try {
    if (plan.shards > plan.subjects) throw InvalidInput("--shards: more shards than subjects");
    {
      const store::Bank source = store::Bank::open(plan.source, store::OpenMode::ReadOnly);
      plan.source_ids = source.list();
      plan.tmpl = source.read_template();
      for (const std::string& id : plan.source_ids)
        if (source.link_of(id))
          throw InvalidInput(plan.source.string() + ": subject '" + id +
                             "' is a link into another bank; give a bank that holds its subjects");
    }
    if (plan.source_ids.empty()) throw InvalidInput(plan.source.string() + ": the bank holds no subjects");
    std::filesystem::create_directories(dir);
    const std::string n = std::to_string(plan.subjects);
    for (const std::filesystem::path& p : {dir / ("bank_" + n + ".h5"), dir / ("index_" + n + ".h5")})
      if (std::filesystem::exists(p)) throw InvalidInput(p.string() + " exists; remove it first");
    write_one_file(plan, dir / ("bank_" + n + ".h5"));
    write_sharded(plan, dir / ("index_" + n + ".h5"), dir / ("shards_" + n));
    std::printf("wrote %s and %s (%zu shards in %s)\n", (dir / ("bank_" + n + ".h5")).c_str(),
                (dir / ("index_" + n + ".h5")).c_str(), plan.shards, (dir / ("shards_" + n)).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_bank: %s\n", e.what());
    return 1;
  }
  return 0;
}

// Subject management (pipeline/bank_edit.h) over store::Bank's primitives.
#include "pipeline/bank_edit.h"

#include <map>
#include <optional>
#include <set>

#include "stream/partial_files.h"

namespace skinbank::pipeline {
namespace {

//! The bank open for writing, with its lock file registered for removal on an interrupt (as add does).
struct WritableBank {
  explicit WritableBank(const std::filesystem::path& path)
      : lock_file(store::WriteLock::lock_file(path)),
        bank(store::Bank::open(path, store::OpenMode::ReadWrite)) {}
  const stream::PartialFile lock_file;
  store::Bank bank;
};

}  // namespace

void remove_subjects(const std::filesystem::path& path, const std::vector<std::string>& ids) {
  if (ids.empty()) throw InvalidInput("remove: give at least one subject id");
  WritableBank w(path);
  std::set<std::string> seen;
  for (const std::string& id : ids) {
    if (!seen.insert(id).second) throw InvalidInput("subject '" + id + "' is given twice");
    if (!w.bank.contains(id))
      throw StoreError(path.string() + ": subject '" + id + "' not found in the bank");
  }
  for (const std::string& id : ids) w.bank.remove(id);
}

void rename_subject(const std::filesystem::path& path, const std::string& from, const std::string& to) {
  // Before the bank is opened for writing (which rewrites its superblock).
  if (!store::valid_subject_id(to))
    throw InvalidInput("invalid subject id '" + to +
                       "': use 1 to 128 characters from A-Z a-z 0-9 _ . - (not . or ..)");
  WritableBank w(path);
  if (!w.bank.contains(from))
    throw StoreError(path.string() + ": subject '" + from + "' not found in the bank");
  w.bank.rename(from, to);
}

MergeResult merge_banks(const MergeOptions& o, Progress& progress) {
  if (o.others.empty()) throw InvalidInput("merge: give at least one other bank");
  progress.set_label("opening banks");
  const stream::PartialFile lock_file(store::WriteLock::lock_file(o.bank));
  if (store::Bank::is_new(o.bank)) {
    // A new index: the template of the first bank (every other one is checked against it).
    const store::TemplateRecord tmpl =
        store::Bank::open(o.others.front(), store::OpenMode::ReadOnly).read_template();
    MergeResult r;
    try {
      const stream::PartialFile creating(store::Bank::creating_path(o.bank));
      store::Bank bank = store::Bank::create(o.bank, tmpl);
      r = merge_into(bank, o, progress);
    } catch (...) {
      // Refused before anything came in: the new bank is not left behind, empty.
      std::error_code ec;
      if (store::Bank::open(o.bank, store::OpenMode::ReadOnly).list().empty())
        std::filesystem::remove(o.bank, ec);
      throw;
    }
    r.created = true;
    return r;
  }
  store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadWrite);
  return merge_into(bank, o, progress);
}

MergeResult merge_into(store::Bank& bank, const MergeOptions& o, Progress& progress) {
  if (o.others.empty()) throw InvalidInput("merge: give at least one other bank");
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::weakly_canonical(o.bank, ec);
  std::vector<store::Bank> others;
  std::vector<std::vector<std::string>> coming;  // per other bank, the ids to bring in
  std::map<std::string, std::filesystem::path> incoming;
  MergeResult result;
  result.copied = o.copy;
  for (const std::filesystem::path& other : o.others) {
    const std::filesystem::path canonical = std::filesystem::weakly_canonical(other, ec);
    if (canonical == self) throw InvalidInput("merge: " + other.string() + " is the bank itself");
    store::Bank b = store::Bank::open(other, store::OpenMode::ReadOnly);
    if (!bank.same_template(b))
      throw StoreError("bank " + other.string() + " has another template than " + o.bank.string() +
                       "; its subjects cannot be merged");
    std::vector<std::string> ids;
    for (const std::string& id : b.list()) {
      if (const auto [at, fresh] = incoming.emplace(id, other); !fresh)
        throw StoreError("subject '" + id + "' is in both " + at->second.string() + " and " + other.string());
      if (bank.contains(id)) {
        const std::optional<store::SubjectLink> here = bank.link_of(id);
        if (!o.copy && here && std::filesystem::weakly_canonical(here->resolved, ec) == canonical) {
          ++result.already;
          continue;
        }
        throw StoreError("subject '" + id + "' of " + other.string() + " already exists in " +
                         o.bank.string() + " (rename or remove one of them first)");
      }
      if (!o.copy)
        if (const std::optional<store::SubjectLink> link = b.link_of(id))
          throw StoreError(other.string() + ": subject '" + id + "' is itself a link into " +
                           link->resolved.string() + "; merge that bank instead, or use `copy`");
      ids.push_back(id);
    }
    others.push_back(std::move(b));
    coming.push_back(std::move(ids));
  }
  std::size_t total = 0;
  for (const auto& ids : coming) total += ids.size();
  progress.set_label(o.copy ? "copying subjects" : "linking subjects", total);
  for (std::size_t i = 0; i < others.size(); ++i)
    for (const std::string& id : coming[i]) {
      if (o.copy)
        bank.copy_subject(others[i], id);
      else
        bank.link_subject(others[i], id);
      result.subjects.push_back({id, o.others[i]});
      progress.advance(1);
    }
  return result;
}

store::CompactResult compact_bank(const std::filesystem::path& bank, Progress& progress) {
  const stream::PartialFile lock_file(store::WriteLock::lock_file(bank));
  const stream::PartialFile compacting(store::Bank::compacting_path(bank));
  std::size_t total = 0;
  { total = store::Bank::open(bank, store::OpenMode::ReadOnly).list().size(); }
  progress.set_label("compacting " + bank.filename().string(), total);
  bool first = true;
  return store::Bank::compact(bank, [&](const std::string&) {
    if (!first) progress.advance(1);
    first = false;
  });
}

}  // namespace skinbank::pipeline

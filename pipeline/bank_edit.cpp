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
      : lock_file(path.string() + ".lock"), bank(store::Bank::open(path, store::OpenMode::ReadWrite)) {}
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
  WritableBank w(path);
  if (!w.bank.contains(from))
    throw StoreError(path.string() + ": subject '" + from + "' not found in the bank");
  w.bank.rename(from, to);
}

MergeResult merge_banks(const MergeOptions& o, Progress& progress) {
  if (o.others.empty()) throw InvalidInput("merge: give at least one other bank");
  progress.set_label("opening banks");
  WritableBank w(o.bank);
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::weakly_canonical(o.bank, ec);
  std::vector<store::Bank> others;
  std::map<std::string, std::filesystem::path> incoming;
  for (const std::filesystem::path& other : o.others) {
    if (std::filesystem::weakly_canonical(other, ec) == self)
      throw InvalidInput("merge: " + other.string() + " is the bank itself");
    store::Bank b = store::Bank::open(other, store::OpenMode::ReadOnly);
    if (!w.bank.same_template(b))
      throw StoreError("bank " + other.string() + " has another template than " + o.bank.string() +
                       "; its subjects cannot be merged");
    for (const std::string& id : b.list()) {
      if (w.bank.contains(id))
        throw StoreError("subject '" + id + "' of " + other.string() + " already exists in " +
                         o.bank.string() + " (rename or remove one of them first)");
      if (const auto [at, fresh] = incoming.emplace(id, other); !fresh)
        throw StoreError("subject '" + id + "' is in both " + at->second.string() + " and " + other.string());
      if (!o.copy)
        if (const std::optional<store::SubjectLink> link = b.link_of(id))
          throw StoreError(other.string() + ": subject '" + id + "' is itself a link into " +
                           link->resolved.string() + "; merge that bank instead, or use --copy");
    }
    others.push_back(std::move(b));
  }
  MergeResult result;
  result.copied = o.copy;
  progress.set_label(o.copy ? "copying subjects" : "linking subjects", incoming.size());
  for (std::size_t i = 0; i < others.size(); ++i)
    for (const std::string& id : others[i].list()) {
      if (o.copy)
        w.bank.copy_subject(others[i], id);
      else
        w.bank.link_subject(others[i], id);
      result.subjects.push_back({id, o.others[i]});
      progress.advance(1);
    }
  return result;
}

store::CompactResult compact_bank(const std::filesystem::path& bank, Progress& progress) {
  const stream::PartialFile lock_file(bank.string() + ".lock");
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

// A build by several worker processes (pipeline/sharded_build.h).
#include "pipeline/sharded_build.h"

#include <algorithm>
#include <chrono>
#include <set>

#include "pipeline/template_files.h"
#include "store/bank.h"
#include "stream/file_hash.h"
#include "stream/output_guard.h"
#include "stream/partial_files.h"

namespace skinbank::pipeline {
namespace {

std::string shard_prefix(const std::filesystem::path& bank) { return bank.stem().string() + ".shard-"; }

std::filesystem::path folder_of(const std::filesystem::path& bank) {
  return bank.parent_path().empty() ? std::filesystem::path(".") : bank.parent_path();
}

}  // namespace

std::filesystem::path worker_shard(const std::filesystem::path& bank, unsigned worker) {
  return bank.parent_path() / (shard_prefix(bank) + std::to_string(worker) + ".h5");
}

std::vector<std::filesystem::path> worker_shards(const std::filesystem::path& bank) {
  const std::string prefix = shard_prefix(bank);
  std::vector<std::pair<unsigned long, std::filesystem::path>> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder_of(bank), ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with(prefix) || !name.ends_with(".h5")) continue;
    const std::string number = name.substr(prefix.size(), name.size() - prefix.size() - 3);
    if (number.empty() ||
        !std::all_of(number.begin(), number.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    if (store::Bank::is_new(entry.path())) continue;  // an empty file is no shard
    found.emplace_back(std::stoul(number), bank.parent_path() / name);
  }
  std::sort(found.begin(), found.end());
  std::vector<std::filesystem::path> shards;
  for (auto& [n, path] : found) shards.push_back(std::move(path));
  return shards;
}

std::map<std::string, std::string> stored_sources(const std::filesystem::path& bank) {
  std::map<std::string, std::string> stored;
  const auto take = [&](const std::filesystem::path& path) {
    const store::Bank b = store::Bank::open(path, store::OpenMode::ReadOnly);
    for (const std::string& id : b.list()) {
      // A subject of the bank linked into a missing shard is not stored (its row is done again).
      if (const std::optional<store::SubjectLink> link = b.link_of(id)) {
        std::error_code ec;
        if (!std::filesystem::exists(link->resolved, ec)) continue;
      }
      stored.emplace(id, b.info(id).source_hash);
    }
  };
  if (!store::Bank::is_new(bank)) take(bank);
  for (const std::filesystem::path& shard : worker_shards(bank)) take(shard);
  return stored;
}

struct ShardedBuild::Writer {
  explicit Writer(const std::filesystem::path& path) : lock_file(store::WriteLock::lock_file(path)) {}
  const stream::PartialFile lock_file;
  std::optional<store::Bank> bank;
};

ShardedBuild::ShardedBuild(const BuildOptions& options, bool check_files) : o_(options) {
  if (!check_files) {
    rows_ = read_build_manifest(o_.manifest, o_.defaults, false);
    return;
  }
  stream::InputFiles inputs;
  inputs.add(o_.manifest, "manifest");
  inputs.check_output(o_.bank, "the bank");
  rows_ = read_build_manifest(o_.manifest, o_.defaults);
  for (const BuildRow& r : rows_)
    if (r.add) {
      inputs.add(r.add->scan, "scan");
      if (r.add->fit.landmarks) inputs.add(*r.add->fit.landmarks, "landmark file");
    }
  inputs.check_output(o_.bank, "the bank");
}

ShardedBuild::~ShardedBuild() = default;

ShardedPlan ShardedBuild::plan() {
  writer_ = std::make_unique<Writer>(o_.bank);
  {
    store::WriteLock lock = store::WriteLock::acquire(o_.bank);
    if (store::Bank::is_new(o_.bank)) {
      const stream::PartialFile creating(store::Bank::creating_path(o_.bank));
      writer_->bank.emplace(store::Bank::create(
          o_.bank, load_template(find_template(o_.defaults.template_mesh, o_.defaults.template_landmarks)),
          std::move(lock)));
    } else {
      writer_->bank.emplace(store::Bank::open(o_.bank, std::move(lock)));
    }
  }
  tmpl_ = writer_->bank->read_template();
  const std::map<std::string, std::string> stored = stored_sources(o_.bank);
  ShardedPlan plan;
  for (std::size_t i : largest_first(rows_)) {
    if (!rows_[i].add) {
      BuildRowResult r;
      r.line = rows_[i].line;
      r.id = rows_[i].id;
      r.error = rows_[i].error;
      plan.decided.push_back(std::move(r));
      continue;
    }
    const auto at = stored.find(rows_[i].id);
    plan.todo.push_back(i);
    plan.stored_hash.push_back(at == stored.end() ? std::string() : at->second);
  }
  std::sort(plan.decided.begin(), plan.decided.end(),
            [](const BuildRowResult& a, const BuildRowResult& b) { return a.line < b.line; });
  return plan;
}

BuildRowResult ShardedBuild::add(std::size_t row, unsigned worker, const std::string& stored_hash) {
  const auto start = std::chrono::steady_clock::now();
  const BuildRow& b = rows_.at(row);
  BuildRowResult r;
  r.line = b.line;
  r.id = b.id;
  if (!b.add) {
    r.error = b.error;
    return r;
  }
  r.scan = b.add->scan;
  r.estimated_bytes = add_memory_estimate(b.vertices);
  if (!stored_hash.empty()) {
    try {
      const std::string hash = stream::hash_file(r.scan);
      if (hash == stored_hash)
        r.status = RowStatus::Skipped;
      else
        r.error = "subject '" + r.id + "' is stored from another scan (its source hash " + stored_hash +
                  " differs from " + r.scan.string() + "); remove it first";
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    return r;
  }
  try {
    if (!tmpl_) tmpl_ = store::Bank::open(o_.bank, store::OpenMode::ReadOnly).read_template();
    const std::filesystem::path shard = worker_shard(o_.bank, worker);
    if (store::Bank::is_new(shard)) {
      const stream::PartialFile lock_file(store::WriteLock::lock_file(shard));
      const stream::PartialFile creating(store::Bank::creating_path(shard));
      store::Bank::create(shard, *tmpl_);  // closed again: add opens it
    }
    AddOptions a = *b.add;
    a.bank = shard;
    a.id = b.id;
    a.replace = false;
    r.result = pipeline::add(a);
    r.status = RowStatus::Added;
  } catch (const std::exception& e) {
    r.status = RowStatus::Failed;
    r.error = e.what();
    if (r.error.empty()) r.error = "failed";
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

MergeResult ShardedBuild::write_index(Progress& progress) {
  if (!writer_ || !writer_->bank) throw InvalidInput("write_index: plan() was not called in this worker");
  MergeOptions m;
  m.bank = o_.bank;
  m.others = worker_shards(o_.bank);
  // A link into a shard that is gone, whose subject was added again into a shard: the old link goes
  // (stored_sources did not count it) and the new one comes in.
  std::set<std::string> in_shards;
  for (const std::filesystem::path& shard : m.others)
    for (const std::string& id : store::Bank::open(shard, store::OpenMode::ReadOnly).list())
      in_shards.insert(id);
  for (const std::string& id : writer_->bank->list())
    if (const std::optional<store::SubjectLink> link = writer_->bank->link_of(id)) {
      std::error_code ec;
      if (in_shards.count(id) && !std::filesystem::exists(link->resolved, ec)) writer_->bank->remove(id);
    }
  MergeResult result;
  if (!m.others.empty()) result = merge_into(*writer_->bank, m, progress);
  writer_->bank.reset();
  writer_.reset();
  return result;
}

}  // namespace skinbank::pipeline

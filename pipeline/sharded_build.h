#pragma once
// A build by several worker processes (the MPI ranks of skinbank-mpi): every worker reads the same
// manifest, takes the next row of a shared hand-out order (largest scan first) and adds it into a shard
// bank of its own next to the bank; when all are done one worker writes the bank as an index whose
// subjects are HDF5 external links into the shards (merge_into). No MPI here: the front end gives the
// workers their rows and their numbers, and says when all are done.
//
// Resuming: a row whose subject is stored with the same source hash in the bank or in any worker shard
// on disk (another number of workers before included) is skipped. A worker killed mid-add loses that
// add only; its shard keeps every subject it committed (commits are crash-safe, store/bank.h).
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/bank_edit.h"
#include "pipeline/build.h"

namespace skinbank::pipeline {

//! Worker `worker`'s shard of `bank`: <bank stem>.shard-<worker>.h5 in the bank's folder.
std::filesystem::path worker_shard(const std::filesystem::path& bank, unsigned worker);

//! The worker shards of `bank` on disk (any worker count), by worker number.
std::vector<std::filesystem::path> worker_shards(const std::filesystem::path& bank);

//! The subjects stored in `bank` (when it exists; its links followed) and in its worker shards:
//! id -> source hash. \throw StoreError naming a bank or shard that does not open.
std::map<std::string, std::string> stored_sources(const std::filesystem::path& bank);

//! What worker 0 decided before any worker writes.
struct ShardedPlan {
  std::vector<std::size_t> todo;  //!< rows to hand out, largest scan first
  //! Per row of todo: the source hash its subject is stored with (in the bank or a shard), or "": the
  //! worker that gets it checks the scan against it (so the hashing of a resume is spread too).
  std::vector<std::string> stored_hash;
  //! Rows that cannot run (malformed, a missing file), in manifest order.
  std::vector<BuildRowResult> decided;
};

class ShardedBuild {
 public:
  //! Reads the manifest (options.shard, replace, jobs and max_memory are not used). Worker 0
  //! (check_files) checks every row's files and reads each scan's header for the hand-out order, and
  //! that the bank is no input; the other workers only parse the manifest (one file open each, not
  //! one per scan, for many workers on a shared filesystem). \throw as read_build_manifest.
  ShardedBuild(const BuildOptions& options, bool check_files);
  ~ShardedBuild();
  ShardedBuild(const ShardedBuild&) = delete;
  ShardedBuild& operator=(const ShardedBuild&) = delete;

  const std::vector<BuildRow>& rows() const { return rows_; }

  //! Worker 0 only, before the others write: takes the bank's writer lock until write_index (a second
  //! build of the same bank is refused), creates the bank when missing (the template of the options)
  //! and decides every row. \throw StoreError when the bank is locked or a shard does not open.
  ShardedPlan plan();

  //! Any worker, after plan: row `row` with its stored_hash from the plan. Stored already (the hash
  //! given): skipped when the scan's hash is that one, else failed (stored from another scan). Else
  //! added into worker `worker`'s shard (created with the bank's template when missing), one add at
  //! a time. A failure is in the result, not thrown.
  BuildRowResult add(std::size_t row, unsigned worker, const std::string& stored_hash = {});

  //! Worker 0, after every worker is done: links into the bank every subject of the worker shards that
  //! it does not link yet (a link into a shard file that is gone gives way to the subject's new shard).
  //! \throw as merge_into (the bank is then as before, but for such links removed).
  MergeResult write_index(Progress& progress = quiet_progress());

 private:
  BuildOptions o_;
  std::vector<BuildRow> rows_;
  std::optional<store::TemplateRecord> tmpl_;
  struct Writer;
  std::unique_ptr<Writer> writer_;  // worker 0: the bank, open for writing from plan to write_index
};

}  // namespace skinbank::pipeline

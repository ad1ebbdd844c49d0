#pragma once
// The `build` operation: many scans into one bank from a CSV manifest, resumable, a failed row reported
// and the batch going on. Several adds run at once, as many as the cores and a memory budget allow
// (several small scans together, a big one alone); each writes its subject into a shard file of its
// own (a bank of one subject next to the bank), and the one writer of the bank copies the finished
// subjects in, one at a time (store::Bank::copy_subject), so the bank is changed only by commits.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/add.h"
#include "pipeline/progress.h"

namespace skinbank::pipeline {

//! A manifest row: its add, or why the row cannot run.
struct BuildRow {
  std::size_t line = 0;  //!< line of the manifest
  std::string id;
  std::optional<AddOptions> add;  //!< empty when the row is malformed or names a missing file
  std::string error;
  std::uint64_t vertices = 0;  //!< the scan's vertex count, from its header (the memory estimate)
};

//! Reads a build manifest: CSV with a header naming `id`, `scan` (required) and any of `landmarks`,
//! `up`, `front`, `stages`, `unit`, `force`, `domain_levels`, `simplified_triangles`, `simplified_levels`
//! (paths relative to the manifest; an empty field takes `defaults`). Every row is checked here: a
//! malformed value, an invalid or repeated id, a missing or unreadable scan or landmark file makes that
//! row fail, not the manifest. With check_files false the files are not looked at (no row fails for
//! them, vertices stays 0): for a worker that runs the rows another one checked.
//! \throw FormatError naming the manifest and line on an unknown column, a header without id or scan,
//!        a row with another number of fields than the header, or an unreadable manifest.
std::vector<BuildRow> read_build_manifest(const std::filesystem::path& manifest, const AddOptions& defaults,
                                          bool check_files = true);

//! Shard `index` of `count` (0 <= index < count) of a build's rows: see deal_rows.
struct ShardSpec {
  unsigned index = 0, count = 1;
};

//! "K/N" with 0 <= K < N. \throw InvalidInput naming the text.
ShardSpec parse_shard(const std::string& text);

//! A memory size: "8G", "512M", "1.5GiB", or a number of bytes. \throw OptionError naming max_memory.
std::uint64_t parse_memory_size(const std::string& text);

//! Row indexes in the order a build hands them out: the largest scan (vertex count from its header)
//! first, equal ones (and rows that cannot run, counted as 0 vertices) in manifest order.
std::vector<std::size_t> largest_first(const std::vector<BuildRow>& rows);

//! The rows of shard k of n, in manifest order: rows k, k + n, k + 2n, ... The deal depends on the
//! manifest only, never on which scans exist or how large they are, so that shard jobs started at
//! different times (a scan still being copied) still put every row in exactly one shard.
std::vector<std::size_t> deal_rows(const std::vector<BuildRow>& rows, const ShardSpec& shard);

struct BuildOptions {
  std::filesystem::path bank;  //!< created with the template of `defaults` when missing
  std::filesystem::path manifest;
  AddOptions defaults;   //!< options of every row (its bank, scan and id are ignored)
  bool replace = false;  //!< a stored subject whose scan changed is replaced (else that row fails)
  unsigned jobs = 0;     //!< adds at once at most; 0: the number of cores (1 without a thread-safe HDF5)
  //! Memory the running adds may need together (estimated per scan from its vertex count); a scan
  //! that needs more than this runs alone. 0: half of the physical memory.
  std::uint64_t max_memory = 0;
  //! Only the rows dealt to this shard (deal_rows); the bank is then that shard's bank, which
  //! `merge` links into one index bank.
  ShardSpec shard;
};

enum class RowStatus { Added, Replaced, Skipped, Failed };
const char* row_status_name(RowStatus s);  //!< "added", "replaced", "skipped", "failed"

struct BuildRowResult {
  std::size_t line = 0;
  std::string id;
  std::filesystem::path scan;
  RowStatus status = RowStatus::Failed;
  std::string error;                //!< why it failed (Failed only)
  std::optional<AddResult> result;  //!< Added and Replaced
  std::uint64_t estimated_bytes = 0;
  double seconds = 0;
};

struct BuildResult {
  std::vector<BuildRowResult> rows;  //!< in manifest order (with a shard, only its rows)
  std::size_t added = 0, replaced = 0, skipped = 0, failed = 0;
  unsigned jobs = 0;  //!< adds at once at most
  std::uint64_t max_memory = 0;
  std::size_t most_at_once = 0;  //!< the most adds that did run at once
  double seconds = 0;
};

//! "row <line> (id <id>): <error>": a failed row as a build tells it to Progress::failed.
std::string row_problem(const BuildRowResult& r);

//! Counts a row that ended with `status` in the result's added, replaced, skipped or failed.
void count_row(BuildResult& result, RowStatus status);

//! The memory add is estimated to need for a scan of `vertices` vertices.
std::uint64_t add_memory_estimate(std::uint64_t vertices);

//! Builds the bank from the manifest. A row whose subject is stored with the same source hash is
//! skipped; one stored from another scan fails unless options.replace. A failed row is told to
//! progress.failed ("row <line> (id <id>): <problem>", from the calling thread) as it ends, and is in the
//! result. Throws only when the whole build cannot run (manifest, bank, lock).
BuildResult build(const BuildOptions& options, Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline

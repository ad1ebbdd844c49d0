#pragma once
// Operations spread over the workers of one job (skinbank-mpi's ranks): `build` into a shard per worker
// and an index bank (pipeline/sharded_build.h), and the jobs of an augment manifest. The front end
// connects the workers through a WorkerTransport; no MPI here.
//
// Hand-out: every worker, worker 0 included, works. The positions to do are one list every worker
// holds (largest scan first); a worker that is free asks worker 0 for the next position and gets it.
// Worker 0 answers from a dispatcher thread of its own (the transport waits for a request without
// holding a core, so worker 0's main thread does its own work), and takes its own positions from the
// same counter. Every collective step ends with all workers agreeing whether it went well; a step that
// failed anywhere is reported once and every worker gives up.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/augment.h"
#include "pipeline/bank_edit.h"
#include "pipeline/build.h"

namespace skinbank::pipeline {

//! What the workers of a distributed run need from the front end that connects them. The collective
//! calls are made by every worker in the same order. Worker 0's dispatcher thread calls wait_for_ask
//! and give_position while its main thread makes no other call (it joins the dispatcher first).
class WorkerTransport {
 public:
  virtual ~WorkerTransport() = default;
  virtual unsigned worker() const = 0;  //!< this worker's number, 0 to workers() - 1
  virtual unsigned workers() const = 0;
  //! Every worker's flag, in worker order, on every worker (collective).
  virtual std::vector<bool> gather_flags(bool mine) = 0;
  //! Worker 0's values on every worker (collective).
  virtual void broadcast(std::vector<std::uint64_t>& values) = 0;
  virtual void broadcast(std::string& text) = 0;
  //! Every worker's text on worker 0, in worker order; empty elsewhere (collective).
  virtual std::vector<std::string> gather(const std::string& text) = 0;
  //! A worker other than 0: asks worker 0 for the next position and returns it.
  virtual std::uint64_t ask_position() = 0;
  //! Worker 0: waits for a worker's request, without holding a core; returns that worker's number.
  virtual unsigned wait_for_ask() = 0;
  virtual void give_position(unsigned worker, std::uint64_t position) = 0;
};

//! Where a distributed run says what went wrong with one of its steps, a line each: `worker` names the
//! worker when the problem is that worker's alone (empty: worker 0's, or every worker's alike). A row
//! that fails is told to the run's Progress instead (Progress::failed).
using WorkerProblems = std::function<void(std::optional<unsigned> worker, const std::string& problem)>;

//! Runs body on every worker; true on all of them when it went well everywhere. A failure is reported
//! once: by worker 0 when it failed there (every worker failing alike, e.g. a bad manifest), else by
//! each worker that failed, naming it.
bool on_every_worker(WorkerTransport& transport, const std::function<void()>& body,
                     const WorkerProblems& report);

//! Calls work(p) for every position p in [0, count), each on the first worker that is free. Returns
//! when every worker is done. work must not throw.
void hand_out(WorkerTransport& transport, std::size_t count, const std::function<void(std::size_t)>& work);

struct DistributedBuildResult {
  BuildResult build;        //!< worker 0: every row, in manifest order; elsewhere empty
  MergeResult index;        //!< worker 0: the subjects linked into the index bank
  std::string index_error;  //!< why the index was not written ("" when it was)
  std::size_t shards = 0;   //!< worker shard files beside the bank
};

//! `build` spread over the workers (pipeline/sharded_build.h), the bank written by worker 0 as an index
//! of the shards. A failed row is told to progress.failed ("row N (id X): ...", by the worker that ran
//! it, or worker 0 for a row that could not run) and the run goes on. Empty (on every worker) when a
//! step failed (reported).
std::optional<DistributedBuildResult> distributed_build(const BuildOptions& options,
                                                        WorkerTransport& transport,
                                                        const WorkerProblems& report,
                                                        Progress& progress = quiet_progress());

struct DistributedAugmentOptions {
  AugmentOptions augment;
  std::filesystem::path manifest;
  std::filesystem::path output;    //!< the folder of the outputs (created)
  std::vector<std::string> skins;  //!< a manifest row's skins column wins
};

//! One manifest row as a worker ran it.
struct DistributedAugmentRow {
  std::size_t line = 0;
  unsigned worker = 0;
  bool ok = false;
  std::string input;
  std::vector<std::string> outputs;
  std::uint64_t triangles = 0;
  double fit_rms = 0, seconds = 0;
  std::string error;
};
//! The row's JSON (`rank` names the worker); the same keys read back by augment_row_from_json.
nlohmann::json augment_row_json(const DistributedAugmentRow& row);
DistributedAugmentRow augment_row_from_json(const nlohmann::json& j);

struct DistributedAugmentResult {
  std::vector<DistributedAugmentRow> rows;  //!< worker 0: every row, in manifest order; elsewhere empty
  std::size_t failed = 0;
};

//! The jobs of an augment manifest spread over the workers, one job at a time per worker (its memory is
//! one scan, one base and one streamed output). A failed job is told to progress.failed ("<manifest>
//! line N: ...", by the worker that ran it) and the run goes on. Empty (on every worker) when a step
//! failed (reported).
std::optional<DistributedAugmentResult> distributed_augment(const DistributedAugmentOptions& options,
                                                            WorkerTransport& transport,
                                                            const WorkerProblems& report,
                                                            Progress& progress = quiet_progress());

//! build_json with the workers ("ranks"), the shard files, the subjects linked and the index's error.
nlohmann::json distributed_build_json(const DistributedBuildResult& r, const std::filesystem::path& bank,
                                      unsigned workers);
//! build_table and what became of the index.
std::string distributed_build_text(const DistributedBuildResult& r, const std::filesystem::path& bank,
                                   unsigned workers);
//! {"rows": [augment_row_json], "done", "failed", "ranks"}.
nlohmann::json distributed_augment_json(const DistributedAugmentResult& r, unsigned workers);
//! A line per output written, then "<d> of <n> rows done, <f> failed, on <w> ranks".
std::vector<std::string> distributed_augment_lines(const DistributedAugmentResult& r, unsigned workers);

}  // namespace skinbank::pipeline

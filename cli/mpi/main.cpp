// skinbank-mpi: `build` and `augment --manifest` spread over the ranks of an MPI job, e.g.
//   mpirun -np 64 skinbank-mpi build BANK --manifest scans.csv
// The only file that includes <mpi.h>: it connects the workers of pipeline/distributed.h (the ranks),
// which hand out the rows and run them.
//
// Rank 0 answers the other ranks' requests for positions from a dispatcher thread of its own (MPI_Irecv
// polled every few milliseconds, so it costs no core while rank 0's main thread does its own adds). This
// works on every transport: a one-sided counter (MPI_Fetch_and_op) would depend on the target's
// progress engine where the network has no atomics, and stall every rank while rank 0 computes. MPI
// is initialized with MPI_THREAD_SERIALIZED: while the dispatcher runs, rank 0's main thread makes no
// MPI call (it joins the dispatcher first).
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/detail/process.h"
#include "pipeline/distributed.h"
#include "pipeline/operation_options.h"
#include "pipeline/option_table.h"
#include "stream/partial_files.h"

namespace skinbank::cli {
namespace {

constexpr int kAsk = 1, kGive = 2;

struct World {
  int rank = 0, size = 1;
  int local_size = 1;  //!< ranks on this node
};

World world() {
  World w;
  MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &w.size);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, w.rank, MPI_INFO_NULL, &local);
  MPI_Comm_size(local, &w.local_size);
  MPI_Comm_free(&local);
  return w;
}

//! Threads per rank by default: the node's cores shared by its ranks.
int default_threads(const World& w) {
  return int(std::max(1u, std::thread::hardware_concurrency() / unsigned(std::max(1, w.local_size))));
}

//! The ranks of MPI_COMM_WORLD as the workers of pipeline/distributed.h.
class MpiTransport final : public pipeline::WorkerTransport {
 public:
  explicit MpiTransport(const World& w) : w_(w) {}
  unsigned worker() const override { return unsigned(w_.rank); }
  unsigned workers() const override { return unsigned(w_.size); }
  std::vector<bool> gather_flags(bool mine) override {
    std::vector<int> ok(std::size_t(w_.size), 1);
    int flag = mine ? 1 : 0;
    MPI_Allgather(&flag, 1, MPI_INT, ok.data(), 1, MPI_INT, MPI_COMM_WORLD);
    return std::vector<bool>(ok.begin(), ok.end());
  }
  void broadcast(std::vector<std::uint64_t>& v) override {
    std::uint64_t n = v.size();
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    v.resize(n);
    if (n) MPI_Bcast(v.data(), int(n), MPI_UINT64_T, 0, MPI_COMM_WORLD);
  }
  void broadcast(std::string& text) override {
    std::uint64_t n = text.size();
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    text.resize(n);
    if (n) MPI_Bcast(text.data(), int(n), MPI_CHAR, 0, MPI_COMM_WORLD);
  }
  std::vector<std::string> gather(const std::string& text) override {
    int length = int(text.size());
    std::vector<int> lengths(std::size_t(w_.size)), offsets(std::size_t(w_.size));
    MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::string all;
    if (w_.rank == 0) {
      int at = 0;
      for (int r = 0; r < w_.size; ++r) {
        offsets[std::size_t(r)] = at;
        at += lengths[std::size_t(r)];
      }
      all.resize(std::size_t(at));
    }
    MPI_Gatherv(text.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, 0,
                MPI_COMM_WORLD);
    std::vector<std::string> out;
    if (w_.rank == 0)
      for (int r = 0; r < w_.size; ++r)
        out.push_back(all.substr(std::size_t(offsets[std::size_t(r)]), std::size_t(lengths[std::size_t(r)])));
    return out;
  }
  std::uint64_t ask_position() override {
    int ask = 0;
    std::uint64_t position = 0;
    MPI_Send(&ask, 1, MPI_INT, 0, kAsk, MPI_COMM_WORLD);
    MPI_Recv(&position, 1, MPI_UINT64_T, 0, kGive, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    return position;
  }
  unsigned wait_for_ask() override {
    MPI_Request request;
    MPI_Status status;
    MPI_Irecv(&ask_, 1, MPI_INT, MPI_ANY_SOURCE, kAsk, MPI_COMM_WORLD, &request);
    for (int arrived = 0;;) {
      MPI_Test(&request, &arrived, &status);
      if (arrived) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return unsigned(status.MPI_SOURCE);
  }
  void give_position(unsigned worker, std::uint64_t position) override {
    MPI_Send(&position, 1, MPI_UINT64_T, int(worker), kGive, MPI_COMM_WORLD);
  }
  //! Rank 0's exit code on every rank.
  int agree(int rc) {
    MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
    return rc;
  }

 private:
  World w_;
  int ask_ = 0;
};

//! A problem of a distributed run, once, as "skinbank-mpi COMMAND: [rank R: ]problem".
pipeline::WorkerProblems problems_of(const std::string& command) {
  return [command](std::optional<unsigned> worker, const std::string& problem) {
    say_error("skinbank-mpi " + command + ": " + (worker ? "rank " + std::to_string(*worker) + ": " : "") +
              problem);
  };
}

// ---- build ----

struct BuildArgs {
  pipeline::BuildOptions build;
  int threads = 0;
  bool json = false;
};

int run_build(const BuildArgs& a, const World& w) {
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads ? a.threads : default_threads(w));
  MpiTransport transport(w);
  Progress progress("build", 0, "skinbank-mpi build: ");
  const std::optional<pipeline::DistributedBuildResult> r =
      pipeline::distributed_build(a.build, transport, problems_of("build"), progress);
  if (!r) return 1;
  if (w.rank == 0 && a.json)
    say_json(pipeline::distributed_build_json(*r, a.build.bank, transport.workers()));
  else if (w.rank == 0)
    say(pipeline::distributed_build_text(*r, a.build.bank, transport.workers()));
  return transport.agree(w.rank == 0 && (r->build.failed || !r->index_error.empty()) ? 1 : 0);
}

void register_mpi_build(CLI::App& app, const World& w) {
  auto a = std::make_shared<BuildArgs>();
  CLI::App* cmd = app.add_subcommand(
      "build",
      "Add the scans of a CSV manifest to a bank, spread over the MPI ranks: rows handed out one at a time, "
      "largest scan first, to whichever rank is free; each rank writes its own shard file next to the bank "
      "(<bank stem>.shard-<rank>.h5), and the bank becomes an index whose subjects link into the shards. "
      "Resumable: a row whose subject is in the bank or in any shard (from the same scan) is skipped");
  add_build_options(*cmd, a->build);
  cmd->add_flag("--json", a->json, "Print the summary as JSON (rank 0)");
  cmd->add_option("--threads", a->threads,
                  "Threads per rank (default: the node's cores divided by the ranks on the node)")
      ->check(CLI::Range(1, 1024));
  cmd->callback([a, &w] {
    if (run_build(*a, w) != 0) throw CLI::RuntimeError(1);
  });
}

// ---- augment --manifest ----

struct AugmentArgs {
  pipeline::DistributedAugmentOptions options;
  std::string skins;
  int threads = 0;
  bool json = false;
};

int run_augment(AugmentArgs a, const World& w) {
  ThreadLimit limit(a.threads ? a.threads : default_threads(w));
  MpiTransport transport(w);
  a.options.skins = pipeline::split_list(a.skins);
  Progress progress("augment", 0, "skinbank-mpi augment: ");
  const std::optional<pipeline::DistributedAugmentResult> r =
      pipeline::distributed_augment(a.options, transport, problems_of("augment"), progress);
  if (!r) return 1;
  if (w.rank == 0 && a.json)
    say_json(pipeline::distributed_augment_json(*r, transport.workers()));
  else if (w.rank == 0)
    for (const std::string& line : pipeline::distributed_augment_lines(*r, transport.workers())) say(line);
  return transport.agree(w.rank == 0 && r->failed ? 1 : 0);
}

void register_mpi_augment(CLI::App& app, const World& w) {
  auto a = std::make_shared<AugmentArgs>();
  CLI::App* cmd = app.add_subcommand(
      "augment",
      "Run the jobs of an augment manifest spread over the MPI ranks: one job at a time per rank, handed out "
      "largest input first to whichever rank is free");
  cmd->add_option("bank", a->options.augment.bank, "Bank file")->required()->check(input_file());
  cmd->add_option("--manifest", a->options.manifest,
                  "CSV of jobs: header with input,landmarks,skins,exaggeration,output (paths relative to the "
                  "manifest; outputs relative to -o)")
      ->required()
      ->check(input_file());
  cmd->add_option("--skin", a->skins, "Skins to use, comma-separated (a manifest row's skins column wins)");
  cmd->add_option("-o,--output", a->options.output, "Output folder")->required();
  add_table_options(*cmd, pipeline::augment_options(), a->options.augment);
  cmd->add_option("--threads", a->threads,
                  "Threads per rank (default: the node's cores divided by the ranks on the node)")
      ->check(CLI::Range(1, 1024));
  cmd->add_flag("--json", a->json, "Print the summary as JSON (rank 0)");
  cmd->callback([cmd, a, &w] {
    check_exaggeration_usage(*cmd, true);
    if (run_augment(*a, w) != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace
}  // namespace skinbank::cli

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  if (provided < MPI_THREAD_SERIALIZED) {
    std::fprintf(stderr, "skinbank-mpi: the MPI library does not allow MPI calls from a second thread\n");
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  skinbank::pipeline::use_one_malloc_arena();
  skinbank::stream::install_interrupt_cleanup();
  const skinbank::cli::World w = skinbank::cli::world();
  int rc = 0;
  {
    CLI::App app{"skinbank-mpi: skinbank build and augment --manifest across the ranks of an MPI job"};
    app.name("skinbank-mpi");
    app.set_version_flag("--version", std::function<std::string()>(
                                          [] { return skinbank::cli::version_text("skinbank-mpi"); }));
    app.require_subcommand(1);
    skinbank::cli::register_mpi_build(app, w);
    skinbank::cli::register_mpi_augment(app, w);
    // Every rank parses the same arguments; rank 0 alone says what is wrong with them.
    rc = skinbank::cli::parse_and_run(app, argc, argv, w.rank == 0);
  }
  MPI_Finalize();
  return rc;
}

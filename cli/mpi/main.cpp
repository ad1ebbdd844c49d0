// skinbank-mpi: `build` and `augment --manifest` spread over the ranks of an MPI job, e.g.
//   mpirun -np 64 skinbank-mpi build BANK --manifest scans.csv
// The only file that includes <mpi.h>; the work itself is pipeline/sharded_build.h and pipeline/augment.h.
//
// Hand-out: every rank, rank 0 included, works. The rows to do are one list every rank holds, largest
// scan first; a rank that is free asks rank 0 for the next position of that list and gets it. Rank 0
// answers from a dispatcher thread of its own (MPI_Irecv polled every few milliseconds, so it costs no
// core while rank 0's main thread does its own adds), and takes its own positions from the same
// counter without MPI. This works on every transport: a one-sided counter (MPI_Fetch_and_op) would
// depend on the target's progress engine where the network has no atomics, and stall every rank while
// rank 0 computes. MPI is initialized with MPI_THREAD_SERIALIZED: while the dispatcher runs, rank 0's
// main thread makes no MPI call (it joins the dispatcher first).
//
// Errors: every collective step ends with all ranks agreeing whether it went well; a step that failed
// anywhere is reported once (by rank 0 when it failed there) and every rank exits 1.
#include <mpi.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cli/build_report.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/augment.h"
#include "pipeline/operation_options.h"
#include "pipeline/process.h"
#include "pipeline/sharded_build.h"
#include "pipeline/subject_frames.h"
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

//! Runs body on every rank; true on all of them when it went well everywhere. A failure is printed
//! once: by rank 0 when it failed there (every rank failing alike, e.g. a bad manifest), else by each
//! rank that failed, naming it.
bool everywhere(const World& w, const std::string& command, const std::function<void()>& body) {
  std::string error;
  try {
    body();
  } catch (const std::exception& e) {
    error = e.what();
    if (error.empty()) error = "failed";
  }
  std::vector<int> ok(std::size_t(w.size), 1);
  int mine = error.empty() ? 1 : 0;
  MPI_Allgather(&mine, 1, MPI_INT, ok.data(), 1, MPI_INT, MPI_COMM_WORLD);
  if (!error.empty() && (w.rank == 0 || ok[0] == 1))
    say_error("skinbank-mpi " + command + ": " +
              (w.rank == 0 ? "" : "rank " + std::to_string(w.rank) + ": ") + error);
  return std::all_of(ok.begin(), ok.end(), [](int v) { return v == 1; });
}

void broadcast(const World& w, std::vector<std::uint64_t>& v) {
  std::uint64_t n = v.size();
  MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  v.resize(n);
  if (n) MPI_Bcast(v.data(), int(n), MPI_UINT64_T, 0, MPI_COMM_WORLD);
  (void)w;
}

//! Rank 0's strings on every rank (none holds a newline: source hashes).
void broadcast(const World& w, std::vector<std::string>& v) {
  std::string joined;
  if (w.rank == 0)
    for (const std::string& s : v) joined += s + "\n";
  std::uint64_t n = joined.size();
  MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  joined.resize(n);
  if (n) MPI_Bcast(joined.data(), int(n), MPI_CHAR, 0, MPI_COMM_WORLD);
  if (w.rank == 0) return;
  v.clear();
  for (std::size_t at = 0; at < joined.size();) {
    const std::size_t end = joined.find('\n', at);
    v.push_back(joined.substr(at, end - at));
    at = end + 1;
  }
}

//! Every rank's text, on rank 0 (in rank order); empty elsewhere.
std::vector<std::string> gather(const World& w, const std::string& text) {
  int length = int(text.size());
  std::vector<int> lengths(std::size_t(w.size)), offsets(std::size_t(w.size));
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (w.rank == 0) {
    int at = 0;
    for (int r = 0; r < w.size; ++r) {
      offsets[std::size_t(r)] = at;
      at += lengths[std::size_t(r)];
    }
    all.resize(std::size_t(at));
  }
  MPI_Gatherv(text.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, 0,
              MPI_COMM_WORLD);
  std::vector<std::string> out;
  if (w.rank == 0)
    for (int r = 0; r < w.size; ++r)
      out.push_back(all.substr(std::size_t(offsets[std::size_t(r)]), std::size_t(lengths[std::size_t(r)])));
  return out;
}

//! Calls work(p) for every position p in [0, count), each on the first rank that is free (see the
//! header comment). Returns when every rank is done. work must not throw.
void hand_out(const World& w, std::size_t count, const std::function<void(std::size_t)>& work) {
  if (w.rank != 0) {
    for (;;) {
      int ask = 0;
      std::uint64_t position = 0;
      MPI_Send(&ask, 1, MPI_INT, 0, kAsk, MPI_COMM_WORLD);
      MPI_Recv(&position, 1, MPI_UINT64_T, 0, kGive, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (position >= count) return;
      work(std::size_t(position));
    }
  }
  std::atomic<std::uint64_t> next{0};
  std::thread dispatcher;
  if (w.size > 1)
    dispatcher = std::thread([&] {
      int done = 0, ask = 0;
      while (done < w.size - 1) {
        MPI_Request request;
        MPI_Status status;
        MPI_Irecv(&ask, 1, MPI_INT, MPI_ANY_SOURCE, kAsk, MPI_COMM_WORLD, &request);
        for (int arrived = 0;;) {
          MPI_Test(&request, &arrived, &status);
          if (arrived) break;
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        const std::uint64_t position = next.fetch_add(1);
        MPI_Send(&position, 1, MPI_UINT64_T, status.MPI_SOURCE, kGive, MPI_COMM_WORLD);
        if (position >= count) ++done;
      }
    });
  for (std::uint64_t p; (p = next.fetch_add(1)) < count;) work(std::size_t(p));
  if (dispatcher.joinable()) dispatcher.join();
}

// ---- build ----

struct BuildArgs {
  pipeline::BuildOptions build;
  int threads = 0;
  bool json = false;
};

nlohmann::json row_to_json(std::size_t row, const pipeline::BuildRowResult& r, int rank) {
  nlohmann::json j = {{"row", row},
                      {"line", r.line},
                      {"id", r.id},
                      {"scan", r.scan.string()},
                      {"status", int(r.status)},
                      {"error", r.error},
                      {"seconds", r.seconds},
                      {"estimated_bytes", r.estimated_bytes},
                      {"rank", rank}};
  if (r.result) {
    const store::SubjectInfo& i = r.result->info;
    j["info"] = {{"vertex_count", i.vertex_count},
                 {"triangle_count", i.triangle_count},
                 {"mapped_count", i.mapped_count},
                 {"fit_rms", i.fit_rms},
                 {"fit_quality", i.fit_quality}};
  }
  return j;
}

pipeline::BuildRowResult row_from_json(const nlohmann::json& j) {
  pipeline::BuildRowResult r;
  r.line = j["line"];
  r.id = j["id"];
  r.scan = j["scan"].get<std::string>();
  r.status = pipeline::RowStatus(j["status"].get<int>());
  r.error = j["error"];
  r.seconds = j["seconds"];
  r.estimated_bytes = j["estimated_bytes"];
  if (j.contains("info")) {
    pipeline::AddResult a;
    a.info.id = r.id;
    a.info.vertex_count = j["info"]["vertex_count"];
    a.info.triangle_count = j["info"]["triangle_count"];
    a.info.mapped_count = j["info"]["mapped_count"];
    a.info.fit_rms = j["info"]["fit_rms"].is_number() ? j["info"]["fit_rms"].get<double>() : NAN;
    a.info.fit_quality = j["info"]["fit_quality"].is_number() ? j["info"]["fit_quality"].get<double>() : NAN;
    r.result = a;
  }
  return r;
}

int run_build(const BuildArgs& a, const World& w) {
  const auto start = std::chrono::steady_clock::now();
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads ? a.threads : default_threads(w));
  std::optional<pipeline::ShardedBuild> work;
  if (!everywhere(w, "build", [&] { work.emplace(a.build, w.rank == 0); })) return 1;
  std::vector<std::uint64_t> todo;
  std::vector<std::string> stored_hash;
  std::vector<pipeline::BuildRowResult> decided;
  if (!everywhere(w, "build", [&] {
        if (w.rank != 0) return;
        pipeline::ShardedPlan plan = work->plan();
        todo.assign(plan.todo.begin(), plan.todo.end());
        stored_hash = std::move(plan.stored_hash);
        decided = std::move(plan.decided);
      }))
    return 1;
  broadcast(w, todo);
  broadcast(w, stored_hash);

  nlohmann::json mine = nlohmann::json::array();
  hand_out(w, todo.size(), [&](std::size_t position) {
    const std::size_t row = todo[position];
    const pipeline::BuildRowResult r = work->add(row, unsigned(w.rank), stored_hash[position]);
    if (r.status == pipeline::RowStatus::Failed)
      say_error("skinbank-mpi build: row " + std::to_string(r.line) + " (id " + (r.id.empty() ? "-" : r.id) +
                "): " + r.error);
    mine.push_back(row_to_json(row, r, w.rank));
  });
  const std::vector<std::string> everyone =
      gather(w, mine.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));

  int rc = 0;
  if (w.rank == 0) {
    pipeline::BuildResult result;
    std::vector<std::pair<std::size_t, pipeline::BuildRowResult>> rows;
    for (pipeline::BuildRowResult& r : decided) {
      if (r.status == pipeline::RowStatus::Failed)
        say_error("skinbank-mpi build: row " + std::to_string(r.line) + " (id " +
                  (r.id.empty() ? "-" : r.id) + "): " + r.error);
      rows.emplace_back(r.line, std::move(r));
    }
    for (const std::string& text : everyone)
      for (const nlohmann::json& j : nlohmann::json::parse(text))
        rows.emplace_back(j["line"], row_from_json(j));
    std::sort(rows.begin(), rows.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    for (auto& [line, r] : rows) {
      pipeline::count_row(result, r.status);
      result.rows.push_back(std::move(r));
    }
    std::string index_error;
    pipeline::MergeResult index;
    try {
      index = work->write_index();
    } catch (const std::exception& e) {
      index_error = e.what();
      say_error("skinbank-mpi build: " + a.build.bank.string() +
                ": the index was not written: " + index_error);
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::size_t shards = pipeline::worker_shards(a.build.bank).size();
    if (a.json) {
      nlohmann::json j = build_json(result, a.build.bank);
      j["ranks"] = w.size;
      j["shards"] = shards;
      j["linked"] = index.subjects.size();
      if (!index_error.empty()) j["index_error"] = index_error;
      say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    } else {
      say(build_table(result) + " on " + std::to_string(w.size) + " ranks; index " + a.build.bank.string() +
          ": " + std::to_string(index.subjects.size()) + " subjects linked now, " + std::to_string(shards) +
          " shard files");
    }
    rc = result.failed || !index_error.empty() ? 1 : 0;
  }
  MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return rc;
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
  pipeline::AugmentOptions options;
  std::filesystem::path manifest, output;
  std::string skins;
  int threads = 0;
  bool json = false;
};

int run_augment(const AugmentArgs& a, const World& w) {
  ThreadLimit limit(a.threads ? a.threads : default_threads(w));
  std::optional<pipeline::Augmenter> augmenter;
  std::vector<pipeline::ManifestRow> rows;
  std::vector<std::size_t> order;
  if (!everywhere(w, "augment", [&] {
        const pipeline::AugmentOptions& o = a.options;
        augmenter.emplace(o);
        augmenter->add_input(a.manifest, "manifest");
        stream::InputFiles({{a.options.bank, "bank"}, {a.manifest, "manifest"}}).check_output(a.output, "-o");
        if (w.rank == 0) std::filesystem::create_directories(a.output);
        pipeline::AugmentJob defaults;
        defaults.skins = pipeline::split_list(a.skins);
        defaults.exaggeration = o.exaggeration.factor;
        rows = pipeline::read_manifest(a.manifest, a.output, defaults);
        std::vector<std::uintmax_t> size(rows.size(), 0);
        for (std::size_t i = 0; i < rows.size(); ++i)
          if (rows[i].job) {
            augmenter->add_input(rows[i].job->input, "scan");
            if (rows[i].job->landmarks) augmenter->add_input(*rows[i].job->landmarks, "landmark file");
            std::error_code ec;
            size[i] = std::filesystem::file_size(rows[i].job->input, ec);
          }
        // Largest input first (its file size), as build hands out its rows.
        for (std::size_t i = 0; i < rows.size(); ++i) order.push_back(i);
        std::stable_sort(order.begin(), order.end(),
                         [&](std::size_t x, std::size_t y) { return size[x] > size[y]; });
      }))
    return 1;

  // One job at a time per rank: its memory is one scan, one base and one streamed output.
  nlohmann::json mine = nlohmann::json::array();
  hand_out(w, order.size(), [&](std::size_t position) {
    const std::size_t i = order[position];
    nlohmann::json row = {{"line", rows[i].line}, {"rank", w.rank}};
    try {
      if (!rows[i].job) throw InvalidInput(rows[i].error);
      const pipeline::AugmentResult r = augmenter->run(*rows[i].job);
      std::vector<std::string> outputs;
      for (const auto& p : r.outputs) outputs.push_back(p.string());
      row["ok"] = true;
      row["input"] = rows[i].job->input.string();
      row["outputs"] = outputs;
      row["triangle_count"] = r.triangles;
      row["fit_rms"] = r.fit_rms;
      row["seconds"] = r.seconds;
    } catch (const std::exception& e) {
      row["ok"] = false;
      row["error"] = std::string(e.what()).empty() ? "failed" : e.what();
      say_error("skinbank-mpi augment: " + a.manifest.filename().string() + " line " +
                std::to_string(rows[i].line) + ": " + row["error"].get<std::string>());
    }
    mine.push_back(row);
  });
  const std::vector<std::string> everyone =
      gather(w, mine.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  int rc = 0;
  if (w.rank == 0) {
    nlohmann::json all = nlohmann::json::array();
    for (const std::string& text : everyone)
      for (const nlohmann::json& j : nlohmann::json::parse(text)) all.push_back(j);
    std::sort(all.begin(), all.end(), [](const nlohmann::json& x, const nlohmann::json& y) {
      return x["line"].get<std::size_t>() < y["line"].get<std::size_t>();
    });
    std::size_t failed = 0;
    for (const nlohmann::json& j : all) failed += j["ok"].get<bool>() ? 0 : 1;
    if (a.json) {
      say(nlohmann::json{{"rows", all}, {"done", all.size() - failed}, {"failed", failed}, {"ranks", w.size}}
              .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    } else {
      for (const nlohmann::json& j : all)
        if (j["ok"].get<bool>())
          for (const auto& out : j["outputs"])
            say("line " + std::to_string(j["line"].get<std::size_t>()) + " (rank " +
                std::to_string(j["rank"].get<int>()) + "): wrote " + out.get<std::string>());
      say(std::to_string(all.size() - failed) + " of " + std::to_string(all.size()) + " rows done, " +
          std::to_string(failed) + " failed, on " + std::to_string(w.size) + " ranks");
    }
    rc = failed ? 1 : 0;
  }
  MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return rc;
}

void register_mpi_augment(CLI::App& app, const World& w) {
  auto a = std::make_shared<AugmentArgs>();
  CLI::App* cmd = app.add_subcommand(
      "augment",
      "Run the jobs of an augment manifest spread over the MPI ranks: one job at a time per rank, handed out "
      "largest input first to whichever rank is free");
  cmd->add_option("bank", a->options.bank, "Bank file")->required()->check(input_file());
  cmd->add_option("--manifest", a->manifest,
                  "CSV of jobs: header with input,landmarks,skins,exaggeration,output (paths relative to the "
                  "manifest; outputs relative to -o)")
      ->required()
      ->check(input_file());
  cmd->add_option("--skin", a->skins, "Skins to use, comma-separated (a manifest row's skins column wins)");
  cmd->add_option("-o,--output", a->output, "Output folder")->required();
  add_table_options(*cmd, pipeline::augment_options(), a->options);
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

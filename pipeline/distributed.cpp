// Operations spread over the workers of one job (pipeline/distributed.h).
#include "pipeline/distributed.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "pipeline/detail/subject_frames.h"
#include "pipeline/sharded_build.h"
#include "pipeline/summary.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {
namespace {

//! Worker 0's strings on every worker (none holds a newline: source hashes).
void broadcast_lines(WorkerTransport& t, std::vector<std::string>& v) {
  std::string joined;
  if (t.worker() == 0)
    for (const std::string& s : v) joined += s + "\n";
  t.broadcast(joined);
  if (t.worker() == 0) return;
  v.clear();
  for (std::size_t at = 0; at < joined.size();) {
    const std::size_t end = joined.find('\n', at);
    v.push_back(joined.substr(at, end - at));
    at = end + 1;
  }
}

//! Every worker's JSON array on worker 0, as one list.
std::vector<nlohmann::json> gather_json(WorkerTransport& t, const nlohmann::json& mine) {
  std::vector<nlohmann::json> all;
  for (const std::string& text :
       t.gather(mine.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)))
    for (const nlohmann::json& j : nlohmann::json::parse(text)) all.push_back(j);
  return all;
}

nlohmann::json build_row_json(std::size_t row, const BuildRowResult& r, unsigned worker) {
  nlohmann::json j = {{"row", row},
                      {"line", r.line},
                      {"id", r.id},
                      {"scan", r.scan.string()},
                      {"status", int(r.status)},
                      {"error", r.error},
                      {"seconds", r.seconds},
                      {"estimated_bytes", r.estimated_bytes},
                      {"rank", worker}};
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

BuildRowResult build_row_from_json(const nlohmann::json& j) {
  BuildRowResult r;
  r.line = j["line"];
  r.id = j["id"];
  r.scan = j["scan"].get<std::string>();
  r.status = RowStatus(j["status"].get<int>());
  r.error = j["error"];
  r.seconds = j["seconds"];
  r.estimated_bytes = j["estimated_bytes"];
  if (j.contains("info")) {
    AddResult a;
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

//! Worker 0: the rows it decided and the rows every worker ran, in manifest order, counted.
BuildResult collect_build_rows(std::vector<BuildRowResult> decided, const std::vector<nlohmann::json>& ran,
                               Progress& progress) {
  std::vector<std::pair<std::size_t, BuildRowResult>> rows;
  for (BuildRowResult& r : decided) {
    if (r.status == RowStatus::Failed) progress.failed(row_problem(r));
    rows.emplace_back(r.line, std::move(r));
  }
  for (const nlohmann::json& j : ran) rows.emplace_back(j["line"], build_row_from_json(j));
  std::sort(rows.begin(), rows.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  BuildResult result;
  for (auto& [line, r] : rows) {
    count_row(result, r.status);
    result.rows.push_back(std::move(r));
  }
  return result;
}

}  // namespace

bool on_every_worker(WorkerTransport& t, const std::function<void()>& body, const WorkerProblems& report) {
  std::string error;
  try {
    body();
  } catch (const std::exception& e) {
    error = e.what();
    if (error.empty()) error = "failed";
  }
  const std::vector<bool> ok = t.gather_flags(error.empty());
  if (!error.empty() && (t.worker() == 0 || ok[0]))
    report(t.worker() == 0 ? std::nullopt : std::optional<unsigned>(t.worker()), error);
  return std::all_of(ok.begin(), ok.end(), [](bool v) { return v; });
}

void hand_out(WorkerTransport& t, std::size_t count, const std::function<void(std::size_t)>& work) {
  if (t.worker() != 0) {
    for (;;) {
      const std::uint64_t position = t.ask_position();
      if (position >= count) return;
      work(std::size_t(position));
    }
  }
  std::atomic<std::uint64_t> next{0};
  std::thread dispatcher;
  if (t.workers() > 1)
    dispatcher = std::thread([&] {
      for (unsigned done = 0; done < t.workers() - 1;) {
        const unsigned asking = t.wait_for_ask();
        const std::uint64_t position = next.fetch_add(1);
        t.give_position(asking, position);
        if (position >= count) ++done;
      }
    });
  for (std::uint64_t p; (p = next.fetch_add(1)) < count;) work(std::size_t(p));
  if (dispatcher.joinable()) dispatcher.join();
}

std::optional<DistributedBuildResult> distributed_build(const BuildOptions& o, WorkerTransport& t,
                                                        const WorkerProblems& report, Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::optional<ShardedBuild> work;
  if (!on_every_worker(
          t, [&] { work.emplace(o, t.worker() == 0); }, report))
    return std::nullopt;
  std::vector<std::uint64_t> todo;
  std::vector<std::string> stored_hash;
  std::vector<BuildRowResult> decided;
  const auto plan = [&] {
    if (t.worker() != 0) return;
    ShardedPlan p = work->plan();
    todo.assign(p.todo.begin(), p.todo.end());
    stored_hash = std::move(p.stored_hash);
    decided = std::move(p.decided);
  };
  if (!on_every_worker(t, plan, report)) return std::nullopt;
  t.broadcast(todo);
  broadcast_lines(t, stored_hash);

  nlohmann::json mine = nlohmann::json::array();
  hand_out(t, todo.size(), [&](std::size_t position) {
    const std::size_t row = todo[position];
    const BuildRowResult r = work->add(row, t.worker(), stored_hash[position]);
    if (r.status == RowStatus::Failed) progress.failed(row_problem(r));
    mine.push_back(build_row_json(row, r, t.worker()));
  });
  const std::vector<nlohmann::json> ran = gather_json(t, mine);
  DistributedBuildResult result;
  if (t.worker() != 0) return result;
  result.build = collect_build_rows(std::move(decided), ran, progress);
  try {
    result.index = work->write_index();
  } catch (const std::exception& e) {
    result.index_error = e.what();
    report(std::nullopt, o.bank.string() + ": the index was not written: " + result.index_error);
  }
  result.build.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.shards = worker_shards(o.bank).size();
  return result;
}

nlohmann::json augment_row_json(const DistributedAugmentRow& r) {
  nlohmann::json j = {{"line", r.line}, {"rank", r.worker}, {"ok", r.ok}};
  if (!r.ok) {
    j["error"] = r.error;
    return j;
  }
  j["input"] = r.input;
  j["outputs"] = r.outputs;
  j["triangle_count"] = r.triangles;
  j["fit_rms"] = r.fit_rms;
  j["seconds"] = r.seconds;
  return j;
}

DistributedAugmentRow augment_row_from_json(const nlohmann::json& j) {
  DistributedAugmentRow r;
  r.line = j["line"];
  r.worker = j["rank"];
  r.ok = j["ok"];
  if (!r.ok) {
    r.error = j["error"];
    return r;
  }
  r.input = j["input"];
  r.outputs = j["outputs"].get<std::vector<std::string>>();
  r.triangles = j["triangle_count"];
  r.fit_rms = j["fit_rms"];
  r.seconds = j["seconds"];
  return r;
}

namespace {

//! The manifest's rows, and the order they are handed out in: largest input first (its file size), as
//! build hands out its rows. Every input is one no job may write.
void read_augment_rows(const DistributedAugmentOptions& o, unsigned worker, Augmenter& augmenter,
                       std::vector<ManifestRow>& rows, std::vector<std::size_t>& order) {
  augmenter.add_input(o.manifest, "manifest");
  stream::InputFiles({{o.augment.bank, "bank"}, {o.manifest, "manifest"}}).check_output(o.output, "`output`");
  if (worker == 0) std::filesystem::create_directories(o.output);
  AugmentJob defaults;
  defaults.skins = o.skins;
  defaults.exaggeration = o.augment.exaggeration.factor;
  rows = read_manifest(o.manifest, o.output, defaults);
  std::vector<std::uintmax_t> size(rows.size(), 0);
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (rows[i].job) {
      augmenter.add_input(rows[i].job->input, "scan");
      if (rows[i].job->landmarks) augmenter.add_input(*rows[i].job->landmarks, "landmark file");
      std::error_code ec;
      size[i] = std::filesystem::file_size(rows[i].job->input, ec);
    }
  for (std::size_t i = 0; i < rows.size(); ++i) order.push_back(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t x, std::size_t y) { return size[x] > size[y]; });
}

DistributedAugmentRow run_augment_row(const Augmenter& augmenter, const ManifestRow& row, unsigned worker) {
  DistributedAugmentRow r;
  r.line = row.line;
  r.worker = worker;
  try {
    if (!row.job) throw InvalidInput(row.error);
    const AugmentResult done = augmenter.run(*row.job);
    for (const auto& p : done.outputs) r.outputs.push_back(p.string());
    r.ok = true;
    r.input = row.job->input.string();
    r.triangles = done.triangles;
    r.fit_rms = done.fit_rms;
    r.seconds = done.seconds;
  } catch (const std::exception& e) {
    r.ok = false;
    r.error = std::string(e.what()).empty() ? "failed" : e.what();
  }
  return r;
}

}  // namespace

std::optional<DistributedAugmentResult> distributed_augment(const DistributedAugmentOptions& o,
                                                            WorkerTransport& t, const WorkerProblems& report,
                                                            Progress& progress) {
  std::optional<Augmenter> augmenter;
  std::vector<ManifestRow> rows;
  std::vector<std::size_t> order;
  const auto prepare = [&] {
    augmenter.emplace(o.augment);
    read_augment_rows(o, t.worker(), *augmenter, rows, order);
  };
  if (!on_every_worker(t, prepare, report)) return std::nullopt;
  nlohmann::json mine = nlohmann::json::array();
  hand_out(t, order.size(), [&](std::size_t position) {
    const DistributedAugmentRow r = run_augment_row(*augmenter, rows[order[position]], t.worker());
    if (!r.ok)
      progress.failed(o.manifest.filename().string() + " line " + std::to_string(r.line) + ": " + r.error);
    mine.push_back(augment_row_json(r));
  });
  const std::vector<nlohmann::json> ran = gather_json(t, mine);
  DistributedAugmentResult result;
  if (t.worker() != 0) return result;
  for (const nlohmann::json& j : ran) result.rows.push_back(augment_row_from_json(j));
  std::sort(result.rows.begin(), result.rows.end(),
            [](const DistributedAugmentRow& x, const DistributedAugmentRow& y) { return x.line < y.line; });
  for (const DistributedAugmentRow& r : result.rows) result.failed += r.ok ? 0 : 1;
  return result;
}

nlohmann::json distributed_build_json(const DistributedBuildResult& r, const std::filesystem::path& bank,
                                      unsigned workers) {
  nlohmann::json j = build_json(r.build, bank);
  j["ranks"] = workers;
  j["shards"] = r.shards;
  j["linked"] = r.index.subjects.size();
  if (!r.index_error.empty()) j["index_error"] = r.index_error;
  return j;
}

std::string distributed_build_text(const DistributedBuildResult& r, const std::filesystem::path& bank,
                                   unsigned workers) {
  return build_table(r.build) + " on " + std::to_string(workers) + " ranks; index " + bank.string() + ": " +
         std::to_string(r.index.subjects.size()) + " subjects linked now, " + std::to_string(r.shards) +
         " shard files";
}

nlohmann::json distributed_augment_json(const DistributedAugmentResult& r, unsigned workers) {
  nlohmann::json rows = nlohmann::json::array();
  for (const DistributedAugmentRow& row : r.rows) rows.push_back(augment_row_json(row));
  return {{"rows", rows}, {"done", r.rows.size() - r.failed}, {"failed", r.failed}, {"ranks", workers}};
}

std::vector<std::string> distributed_augment_lines(const DistributedAugmentResult& r, unsigned workers) {
  std::vector<std::string> lines;
  for (const DistributedAugmentRow& row : r.rows)
    for (const std::string& out : row.outputs)
      lines.push_back("line " + std::to_string(row.line) + " (rank " + std::to_string(row.worker) +
                      "): wrote " + out);
  lines.push_back(std::to_string(r.rows.size() - r.failed) + " of " + std::to_string(r.rows.size()) +
                  " rows done, " + std::to_string(r.failed) + " failed, on " + std::to_string(workers) +
                  " ranks");
  return lines;
}

}  // namespace skinbank::pipeline

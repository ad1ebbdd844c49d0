// The build operation (pipeline/build.h): a manifest of scans into one bank, several adds at once.
#include "pipeline/build.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "compute/landmarks/face_detector.h"
#include "pipeline/fit.h"
#include "pipeline/operation_options.h"
#include "pipeline/template_files.h"
#include "store/bank.h"
#include "stream/csv_line.h"
#include "stream/file_hash.h"
#include "stream/mesh_reader.h"
#include "stream/output_guard.h"
#include "stream/partial_files.h"

namespace skinbank::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

// The manifest's columns: the scan and its subject id, then the options of `add` marked kManifest.
std::vector<std::string> manifest_columns() {
  std::vector<std::string> columns = {"id", "scan"};
  for (const std::string& name : add_options().names(kManifest)) columns.push_back(name);
  return columns;
}

std::string column_list(const std::vector<std::string>& columns) {
  std::string s;
  for (const std::string& c : columns) s += (s.empty() ? "" : ", ") + c;
  return s;
}

double physical_memory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && size > 0 ? double(pages) * double(size) : 8.0 * (1ull << 30);
}

}  // namespace

const char* row_status_name(RowStatus s) {
  switch (s) {
    case RowStatus::Added:
      return "added";
    case RowStatus::Replaced:
      return "replaced";
    case RowStatus::Skipped:
      return "skipped";
    case RowStatus::Failed:
      break;
  }
  return "failed";
}

std::string row_problem(const BuildRowResult& r) {
  return "row " + std::to_string(r.line) + " (id " + (r.id.empty() ? "-" : r.id) + "): " + r.error;
}

void count_row(BuildResult& result, RowStatus status) {
  switch (status) {
    case RowStatus::Added:
      ++result.added;
      break;
    case RowStatus::Replaced:
      ++result.replaced;
      break;
    case RowStatus::Skipped:
      ++result.skipped;
      break;
    case RowStatus::Failed:
      ++result.failed;
      break;
  }
}

std::uint64_t add_memory_estimate(std::uint64_t vertices) {
  // add's peak resident memory: a fixed part (libraries, template, domain, detector, buffers) and a
  // part growing with the scan's vertices, both rounded up from what docs/performance.md ("build")
  // reports, since a scan estimated too small could run beside others past the budget.
  constexpr std::uint64_t kFixed = 160ull << 20, kPerVertex = 64;
  return kFixed + kPerVertex * vertices;
}

std::vector<BuildRow> read_build_manifest(const std::filesystem::path& path, const AddOptions& defaults,
                                          bool check_files) {
  const std::filesystem::path dir = path.parent_path();
  const auto resolve = [&](const std::string& p) {
    return std::filesystem::path(p).is_absolute() ? std::filesystem::path(p) : dir / p;
  };
  const std::vector<std::string> columns = manifest_columns();
  std::vector<std::string> header;
  std::vector<BuildRow> rows;
  std::set<std::string> ids;
  for (const auto& [number, fields] : stream::read_csv_lines(path)) {
    if (header.empty()) {
      for (std::string h : fields) {
        std::replace(h.begin(), h.end(), '-', '_');
        if (std::find(columns.begin(), columns.end(), h) == columns.end())
          throw FormatError(path.string(), FormatError::Unit::Line, number,
                            "unknown column '" + h + "' (columns: " + column_list(columns) + ")");
        if (std::find(header.begin(), header.end(), h) != header.end())
          throw FormatError(path.string(), FormatError::Unit::Line, number,
                            "column '" + h + "' is given twice");
        header.push_back(h);
      }
      for (const char* required : {"id", "scan"})
        if (std::find(header.begin(), header.end(), required) == header.end())
          throw FormatError(path.string(), FormatError::Unit::Line, number,
                            std::string("the header has no '") + required + "' column");
      continue;
    }
    if (fields.size() != header.size())
      throw FormatError(
          path.string(), FormatError::Unit::Line, number,
          std::to_string(fields.size()) + " fields, the header has " + std::to_string(header.size()));
    BuildRow row;
    row.line = number;
    try {
      AddOptions a = defaults;
      for (std::size_t i = 0; i < header.size(); ++i) {
        const std::string& c = header[i];
        const std::string& v = fields[i];
        if (c == "id") {
          row.id = v;
          a.id = v;
        } else if (c == "scan") {
          if (v.empty()) throw InvalidInput("empty scan");
          a.scan = resolve(v);
        } else if (v.empty()) {
          continue;  // the default
        } else {
          try {
            add_options().set_text(a, c, c == "landmarks" ? resolve(v).string() : v);
          } catch (const OptionError& e) {  // the column as the manifest spells it
            throw InvalidInput("column " + c + ": " + e.problem());
          }
        }
      }
      if (row.id.empty()) throw InvalidInput("empty id");
      if (!store::valid_subject_id(row.id))
        throw InvalidInput("invalid subject id '" + row.id +
                           "': use 1 to 128 characters from A-Z a-z 0-9 _ . - (not . or ..)");
      if (!ids.insert(row.id).second)
        throw InvalidInput("subject id '" + row.id + "' is on an earlier row too");
      if (check_files) {
        stream::require_regular_file(a.scan);
        if (a.fit.landmarks) stream::require_regular_file(*a.fit.landmarks);
        validate(a);
        row.vertices = stream::MeshReader::open(a.scan)->info().vertex_count;
      }
      row.add = std::move(a);
    } catch (const std::exception& e) {
      row.error = e.what();
    }
    rows.push_back(std::move(row));
  }
  if (header.empty()) throw FormatError(path.string(), "empty manifest (no header)");
  return rows;
}

std::vector<std::size_t> largest_first(const std::vector<BuildRow>& rows) {
  std::vector<std::size_t> order(rows.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const auto size = [&](std::size_t i) { return rows[i].add ? rows[i].vertices : 0; };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return size(a) > size(b); });
  return order;
}

std::vector<std::size_t> deal_rows(const std::vector<BuildRow>& rows, const ShardSpec& shard) {
  std::vector<std::size_t> mine;
  for (std::size_t p = shard.index; p < rows.size(); p += shard.count) mine.push_back(p);
  return mine;
}

namespace {

//! One add running in a thread of its own, into a shard file next to the bank.
struct Job {
  std::size_t row = 0;  // index into the rows
  bool replace = false;
  std::filesystem::path shard;
  std::unique_ptr<stream::PartialFile> shard_file, shard_lock;
  std::optional<AddResult> result;
  std::string error;
  std::thread thread;
  Clock::time_point start;
};

//! The rows of the manifest this build runs (with a shard, only its rows), their scans and landmark
//! files checked not to be the bank.
std::vector<BuildRow> read_rows(const BuildOptions& o) {
  stream::InputFiles inputs;
  inputs.add(o.manifest, "manifest");
  inputs.check_output(o.bank, "the bank");
  std::vector<BuildRow> rows = read_build_manifest(o.manifest, o.defaults);
  if (o.shard.count > 1) {
    std::vector<BuildRow> mine;
    for (std::size_t i : deal_rows(rows, o.shard)) mine.push_back(std::move(rows[i]));
    rows = std::move(mine);
  }
  for (const BuildRow& r : rows)
    if (r.add) {
      inputs.add(r.add->scan, "scan");
      if (r.add->fit.landmarks) inputs.add(*r.add->fit.landmarks, "landmark file");
    }
  inputs.check_output(o.bank, "the bank");
  return rows;
}

//! One build's state, shared by its stages: the bank's one writer, what each row has to do, and the
//! adds running.
class BuildRun {
 public:
  BuildRun(const BuildOptions& o, std::vector<BuildRow> rows, Progress& progress)
      : o_(o), rows_(std::move(rows)), progress_(progress) {
    result_.jobs = o.jobs ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
    if (!store::threads_may_write_banks()) result_.jobs = 1;  // the shards are written from threads
    result_.max_memory = o.max_memory ? o.max_memory : std::uint64_t(physical_memory() / 2);
    result_.rows.resize(rows_.size());
  }

  //! The bank's one writer, for the whole build; a new bank gets the given (or default) template.
  //! Shards a killed build left are removed (only a build holding the bank's lock makes them).
  void open_bank();
  //! What each row has to do: fail, skip (stored from the same scan), add or replace.
  void plan_rows();
  //! The adds: started in manifest order while the cores and the memory budget allow (the first one
  //! always, so a scan bigger than the budget runs alone); each commit is a copy into the bank, made
  //! here, by the bank's one writer.
  void run_adds();
  BuildResult result(Clock::time_point start) {
    result_.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return std::move(result_);
  }

 private:
  void finish(std::size_t i, RowStatus status, std::string error, std::optional<AddResult> added,
              double seconds);
  void show();
  void start_job(std::size_t i);
  //! Waits for an add to end and copies its subject into the bank.
  void commit_next();
  //! A failure of the bank itself (its copy failed and sealed it): the running adds end on their own.
  void abandon_running();

  const BuildOptions& o_;
  const std::vector<BuildRow> rows_;
  Progress& progress_;
  BuildResult result_;
  std::optional<stream::PartialFile> lock_file_;
  std::optional<store::Bank> bank_;
  store::TemplateRecord tmpl_;
  std::deque<std::size_t> pending_;
  std::map<std::size_t, bool> replacing_;
  std::mutex mutex_;
  std::condition_variable ended_;
  std::vector<std::size_t> done_;  // rows whose add ended
  std::map<std::size_t, std::unique_ptr<Job>> running_;
  // Held for the whole build, so that every add finding its landmarks in pictures shares one copy
  // of the face models, read once (landmarks::FaceDetector shares the models of a detector alive).
  std::optional<landmarks::FaceDetector> face_models_;
  std::uint64_t reserved_ = 0;
  std::size_t total_ = 0, committed_ = 0, serial_ = 0;
};

void BuildRun::open_bank() {
  progress_.set_label("opening bank");
  lock_file_.emplace(store::WriteLock::lock_file(o_.bank));
  store::WriteLock lock = store::WriteLock::acquire(o_.bank);
  if (store::Bank::is_new(o_.bank)) {
    const stream::PartialFile creating(store::Bank::creating_path(o_.bank));
    const TemplateFiles files = find_template(o_.defaults.template_mesh, o_.defaults.template_landmarks);
    stream::InputFiles({{files.mesh, "template"}, {files.landmarks, "template landmark file"}})
        .check_output(o_.bank, "the bank");
    bank_.emplace(store::Bank::create(o_.bank, load_template(files), std::move(lock)));
  } else {
    bank_.emplace(store::Bank::open(o_.bank, std::move(lock)));
  }
  tmpl_ = bank_->read_template();
  std::error_code ec;
  const std::string prefix = o_.bank.filename().string() + ".build.";
  const std::filesystem::path folder = o_.bank.parent_path().empty() ? "." : o_.bank.parent_path();
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec))
    if (entry.path().filename().string().starts_with(prefix)) std::filesystem::remove(entry.path(), ec);
}

void BuildRun::finish(std::size_t i, RowStatus status, std::string error, std::optional<AddResult> added,
                      double seconds) {
  BuildRowResult& r = result_.rows[i];
  r.status = status;
  r.error = std::move(error);
  if (r.error.empty() && status == RowStatus::Failed) r.error = "failed";
  r.result = std::move(added);
  r.seconds = seconds;
  count_row(result_, status);
  if (status == RowStatus::Failed) progress_.failed(row_problem(r));
}

void BuildRun::plan_rows() {
  progress_.set_label("checking stored subjects", rows_.size());
  for (std::size_t i = 0; i < rows_.size(); ++i) {
    BuildRowResult& r = result_.rows[i];
    r.line = rows_[i].line;
    r.id = rows_[i].id;
    if (rows_[i].add) {
      r.scan = rows_[i].add->scan;
      r.estimated_bytes = add_memory_estimate(rows_[i].vertices);
    }
    progress_.advance(1);
    if (!rows_[i].add) {
      finish(i, RowStatus::Failed, rows_[i].error, std::nullopt, 0);
      continue;
    }
    try {
      if (bank_->contains(r.id)) {
        const std::string stored = bank_->info(r.id).source_hash;
        if (stream::hash_file(r.scan) == stored) {
          finish(i, RowStatus::Skipped, {}, std::nullopt, 0);
          continue;
        }
        if (!o_.replace)
          throw StoreError("subject '" + r.id + "' is stored from another scan (its source hash " + stored +
                           " differs from " + r.scan.string() + "); use `replace`");
        replacing_[i] = true;
      }
      pending_.push_back(i);
    } catch (const std::exception& e) {
      finish(i, RowStatus::Failed, e.what(), std::nullopt, 0);
    }
  }
  total_ = pending_.size();
}

void BuildRun::show() {
  std::string ids;
  for (const auto& [i, job] : running_) ids += (ids.empty() ? "" : ", ") + result_.rows[i].id;
  progress_.set_label("build: " + std::to_string(committed_) + " of " + std::to_string(total_) +
                      " adds done" + (ids.empty() ? std::string() : "; running " + ids));
}

void BuildRun::start_job(std::size_t i) {
  auto job = std::make_unique<Job>();
  job->row = i;
  job->replace = replacing_.count(i) > 0;
  job->shard = o_.bank.string() + ".build." + std::to_string(::getpid()) + "." + std::to_string(serial_++);
  job->shard_file = std::make_unique<stream::PartialFile>(job->shard);
  job->shard_lock = std::make_unique<stream::PartialFile>(job->shard.string() + ".lock");
  job->start = Clock::now();
  Job* j = job.get();
  AddOptions add = *rows_[i].add;
  add.bank = j->shard;
  add.id = rows_[i].id;
  add.replace = false;
  reserved_ += result_.rows[i].estimated_bytes;
  running_.emplace(i, std::move(job));
  result_.most_at_once = std::max(result_.most_at_once, running_.size());
  j->thread = std::thread([this, j, add] {
    try {
      std::error_code ec;
      std::filesystem::remove(j->shard, ec);
      store::Bank::create(j->shard, tmpl_);  // closed again: add opens it
      j->result = pipeline::add(add);
    } catch (const std::exception& e) {
      j->error = e.what();
      if (j->error.empty()) j->error = "failed";
    }
    std::lock_guard lock(mutex_);
    done_.push_back(j->row);
    ended_.notify_one();
  });
}

void BuildRun::commit_next() {
  std::size_t i = 0;
  {
    std::unique_lock lock(mutex_);
    ended_.wait(lock, [&] { return !done_.empty(); });
    i = done_.front();
    done_.erase(done_.begin());
  }
  std::unique_ptr<Job> job = std::move(running_.at(i));
  running_.erase(i);
  job->thread.join();
  reserved_ -= result_.rows[i].estimated_bytes;
  RowStatus status = job->replace ? RowStatus::Replaced : RowStatus::Added;
  std::string error = job->error;
  if (error.empty()) {
    try {
      bank_->copy_subject(store::Bank::open(job->shard, store::OpenMode::ReadOnly), result_.rows[i].id,
                          job->replace);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  std::error_code ec;
  std::filesystem::remove(job->shard, ec);
  std::filesystem::remove(job->shard.string() + ".lock", ec);
  ++committed_;
  finish(i, error.empty() ? status : RowStatus::Failed, error, error.empty() ? job->result : std::nullopt,
         std::chrono::duration<double>(Clock::now() - job->start).count());
}

void BuildRun::abandon_running() {
  for (auto& [i, job] : running_)
    if (job->thread.joinable()) job->thread.join();
  for (auto& [i, job] : running_) {
    std::error_code ec;
    std::filesystem::remove(job->shard, ec);
  }
}

void BuildRun::run_adds() {
  const bool pictures = std::any_of(pending_.begin(), pending_.end(),
                                    [&](std::size_t i) { return !rows_[i].add->fit.landmarks; });
  if (pictures) try {
      face_models_.emplace(landmarks::default_shape_model(), landmarks::FaceDetector::Loading::Background);
    } catch (const FormatError&) {  // each add that needs the models reports it on its row
    }
  try {
    show();
    while (!pending_.empty() || !running_.empty()) {
      while (!pending_.empty() && running_.size() < result_.jobs &&
             (running_.empty() ||
              reserved_ + result_.rows[pending_.front()].estimated_bytes <= result_.max_memory)) {
        start_job(pending_.front());
        pending_.pop_front();
        show();
      }
      commit_next();
      show();
    }
  } catch (...) {
    abandon_running();
    throw;
  }
}

}  // namespace

BuildResult build(const BuildOptions& o, Progress& progress) {
  build_options().validate(o);
  const auto start = Clock::now();
  progress.set_label("reading the manifest");
  BuildRun run(o, read_rows(o), progress);
  run.open_bank();
  run.plan_rows();
  run.run_adds();
  return run.result(start);
}

}  // namespace skinbank::pipeline

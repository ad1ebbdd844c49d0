#include "pipeline/report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>

#include "compute/self_intersection.h"
#include "core/json_text.h"
#include "pipeline/bank_contents.h"
#include "pipeline/fit.h"
#include "pipeline/render.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "stream/output_guard.h"
#include "stream/partial_files.h"

namespace skinbank::pipeline {
namespace {

namespace fs = std::filesystem;

// What a person looking for misfits should see first about a subject, one phrase each.
std::vector<std::string> subject_warnings(const store::Bank& bank, const std::string& id,
                                          const store::SubjectInfo& info) {
  std::vector<std::string> w;
  if (info.forced) w.push_back("forced: stored although its fit failed the quality check");
  if (std::isfinite(info.fit_quality) && info.fit_quality < kMinFitQuality + 0.1)
    w.push_back("fit quality near the refusal threshold");
  const Mesh base = read_base(bank.path(), id);
  const SelfIntersections crossing = find_self_intersections(base.vertices, base.faces, 0);
  if (crossing.pairs > 0)
    w.push_back("base self-intersects (" + std::to_string(crossing.pairs) + " triangle pairs)");
  // A base vertex this far from the scan (relative to its diagonal) is a fold or a part the scan lacks.
  if (info.fit_max > 0.05) {
    std::ostringstream s;
    s.precision(2);
    s << "far points: the base lies up to " << info.fit_max << " of the scan's diagonal from it";
    w.push_back(s.str());
  }
  if (info.covered_count > 0 && double(info.mapped_count) < 0.95 * double(info.covered_count))
    w.push_back("under 95% of what the template covers is mapped");
  if (bank.landmarks(id).names.empty()) w.push_back("no landmarks stored");
  return w;
}

// The rows a build refused: {id, scan, line, error} of its JSON summary's failed rows.
nlohmann::json refused_rows(const fs::path& log) {
  stream::require_regular_file(log);
  std::ifstream in(log);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("rows") || !j["rows"].is_array())
    throw FormatError(log.string(), "not the JSON summary of a build (what build writes with `json`)");
  nlohmann::json out = nlohmann::json::array();
  for (const auto& row : j["rows"]) {
    if (!row.is_object() || row.value("status", "") != "failed") continue;
    out.push_back({{"id", row.value("id", "")},
                   {"scan", row.value("scan", "")},
                   {"line", row.value("line", 0)},
                   {"error", row.value("error", "")}});
  }
  return out;
}

// JSON that can sit inside <script>: no "</" to end it early.
std::string script_json(const nlohmann::json& j) {
  std::string s = j.dump(-1, ' ', true);
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

std::string html_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

constexpr const char* kStyle = R"(
body { font-family: DejaVu Sans, Verdana, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
.summary { color: #555; margin-bottom: 1em; }
.controls { margin: 0.6em 0; display: flex; gap: 1em; align-items: center; flex-wrap: wrap; }
table { border-collapse: collapse; width: 100%; font-size: 14px; }
th, td { border-bottom: 1px solid #ddd; padding: 4px 8px; text-align: left; vertical-align: middle; }
th { background: #f2f2f2; cursor: pointer; user-select: none; white-space: nowrap; }
th.sorted-asc::after { content: " \25B2"; } th.sorted-desc::after { content: " \25BC"; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.bad { color: #b00020; font-weight: bold; }
img.thumb { width: 128px; height: 128px; object-fit: contain; background: #fff; border: 1px solid #eee; }
.warn { color: #a15c00; } .refused { color: #b00020; }
.pager button { margin: 0 0.3em; }
)";

constexpr const char* kScript = R"(
const data = JSON.parse(document.getElementById('report-data').textContent);
const columns = [
  {key: 'thumbnail', label: 'picture', sort: false},
  {key: 'id', label: 'subject'},
  {key: 'fit_quality', label: 'fit quality', num: true, bad: v => v !== null && v < 0.6},
  {key: 'detection_score', label: 'detection score', num: true},
  {key: 'landmark_residual', label: 'landmark residual', num: true, bad: v => v !== null && v > 0.1},
  {key: 'mapped_of_covered', label: 'mapped of covered', num: true, bad: v => v !== null && v < 0.95},
  {key: 'fit_rms', label: 'fit RMS', num: true},
  {key: 'unit', label: 'unit'},
  {key: 'vertices', label: 'vertices', num: true},
  {key: 'attributes', label: 'attributes'},
  {key: 'warnings', label: 'warnings'},
];
// The page's address may set the view: report.html#filter=m56&sort=fit_rms&desc&warned (for links).
const hash = new URLSearchParams(location.hash.slice(1));
const state = {key: hash.get('sort') || 'fit_quality', asc: !hash.has('desc'), filter: hash.get('filter') || '',
               warnedOnly: hash.has('warned'), page: 0};
document.getElementById('filter').value = state.filter;
document.getElementById('warned').checked = state.warnedOnly;
function cmp(a, b) {
  const x = a[state.key], y = b[state.key];
  const nx = x === null || x === undefined, ny = y === null || y === undefined;
  if (nx || ny) return nx && ny ? 0 : (nx ? -1 : 1);  // unknown first: it needs a look
  const c = Array.isArray(x) ? x.length - y.length : (typeof x === 'number' ? x - y : String(x).localeCompare(String(y)));
  return state.asc ? c : -c;
}
function rows() {
  const f = state.filter.toLowerCase();
  return data.subjects.filter(s => (!state.warnedOnly || s.warnings.length > 0) &&
    (f === '' || (s.id + ' ' + s.warnings.join(' ') + ' ' + s.attributes + ' ' + s.unit).toLowerCase().includes(f)))
    .sort(cmp);
}
function cell(tr, text, cls) { const td = document.createElement('td'); td.textContent = text; if (cls) td.className = cls; tr.appendChild(td); return td; }
function fmt(v) { return v === null || v === undefined ? '-' : (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v.toPrecision(3)) : String(v)); }
function draw() {
  const head = document.getElementById('head');
  head.innerHTML = '';
  for (const c of columns) {
    const th = document.createElement('th');
    th.textContent = c.label;
    th.dataset.key = c.key;
    if (c.key === state.key) th.className = state.asc ? 'sorted-asc' : 'sorted-desc';
    if (c.sort !== false) th.onclick = () => { state.asc = state.key === c.key ? !state.asc : true; state.key = c.key; state.page = 0; draw(); };
    head.appendChild(th);
  }
  const all = rows(), per = data.page_rows, pages = Math.max(1, Math.ceil(all.length / per));
  state.page = Math.min(state.page, pages - 1);
  const body = document.getElementById('body');
  body.innerHTML = '';
  for (const s of all.slice(state.page * per, (state.page + 1) * per)) {
    const tr = document.createElement('tr');
    tr.id = 'subject-' + s.id;
    const td = document.createElement('td');
    if (s.thumbnail) { const img = document.createElement('img'); img.className = 'thumb'; img.loading = 'lazy'; img.alt = s.id; img.src = s.thumbnail; td.appendChild(img); }
    tr.appendChild(td);
    for (const c of columns.slice(1)) {
      const v = s[c.key];
      if (c.key === 'warnings') { cell(tr, v.length ? v.join('; ') : '', 'warn'); continue; }
      cell(tr, fmt(v), (c.num ? 'num' : '') + (c.bad && c.bad(v) ? ' bad' : ''));
    }
    body.appendChild(tr);
  }
  document.getElementById('shown').textContent = all.length + ' of ' + data.subjects.length + ' subjects';
  document.getElementById('page').textContent = 'page ' + (state.page + 1) + ' of ' + pages;
  document.getElementById('prev').disabled = state.page === 0;
  document.getElementById('next').disabled = state.page >= pages - 1;
}
document.getElementById('filter').oninput = e => { state.filter = e.target.value; state.page = 0; draw(); };
document.getElementById('warned').onchange = e => { state.warnedOnly = e.target.checked; state.page = 0; draw(); };
document.getElementById('prev').onclick = () => { state.page--; draw(); };
document.getElementById('next').onclick = () => { state.page++; draw(); };
const refused = document.getElementById('refused');
for (const r of data.refused) {
  const tr = document.createElement('tr');
  cell(tr, r.id || '-'); cell(tr, String(r.line)); cell(tr, r.scan); cell(tr, r.error, 'refused');
  refused.appendChild(tr);
}
draw();
)";

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%d %H:%M UTC", &tm);
  return buffer;
}

//! One subject's row of the page: its figures, warnings and (with thumbnails) its picture.
nlohmann::json subject_row(const store::Bank& bank, const std::string& id, const ReportOptions& o,
                           ReportResult& r, Progress& progress) {
  const store::SubjectInfo info = bank.info(id);
  nlohmann::json s;
  s["id"] = id;
  s["fit_quality"] = json_number(info.fit_quality);
  s["detection_score"] = json_number(info.detection_score);
  s["landmark_residual"] = json_number(info.landmark_residual);
  s["mapped_of_covered"] = info.covered_count
                               ? nlohmann::json(double(info.mapped_count) / double(info.covered_count))
                               : nlohmann::json();
  s["fit_rms"] = json_number(info.fit_rms);
  s["vertices"] = info.vertex_count;
  const auto params =
      nlohmann::json::parse(info.parameters_json.empty() ? "{}" : info.parameters_json, nullptr, false);
  s["unit"] = params.is_object() && params.contains("units") && params["units"].is_string()
                  ? params["units"].get<std::string>()
                  : std::string("unknown");
  s["attributes"] = stream::describe(bank.attributes(id));
  s["landmark_method"] = info.landmark_method;
  const std::vector<std::string> warnings = subject_warnings(bank, id, info);
  s["warnings"] = warnings;
  r.warned += !warnings.empty();
  s["thumbnail"] = nullptr;
  if (!o.thumbnails) return s;
  RenderPictureOptions picture;
  picture.inputs = {o.bank};
  picture.subjects = {id};
  picture.output = r.folder / (id + ".png");
  picture.views = parse_views("face");
  picture.picture.width = picture.picture.height = o.thumbnail;
  picture.picture.background = {255, 255, 255, 255};
  picture.picture.label_style = render::LabelStyle::None;
  picture.stored_landmarks = !bank.landmarks(id).names.empty();
  picture.base_overlay = true;
  picture.what = SubjectPicture::Scan;
  render_picture(picture, progress);
  s["thumbnail"] = r.folder.filename().string() + "/" + id + ".png";
  ++r.thumbnails;
  return s;
}

//! The page: the summary, the controls, the tables (filled by the script from `data`).
std::string report_page(const ReportOptions& o, const ReportResult& r, const nlohmann::json& data) {
  std::ostringstream page;
  page
      << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>skinbank report: "
      << html_text(o.bank.filename().string()) << "</title>\n<style>" << kStyle
      << "</style>\n</head>\n<body>\n"
      << "<h1>" << html_text(o.bank.filename().string()) << "</h1>\n<div class=\"summary\">" << r.subjects
      << " subjects, " << r.warned << " with warnings, " << r.refused << " refused by the build; made "
      << utc_now() << " by skinbank " << SKINBANK_VERSION
      << ". Pictures: the scan from the front of its face, "
      << "its landmarks (dots) and its base model's edges (blue). Sorted worst fit first; click a heading to "
      << "sort by it.</div>\n"
      << "<div class=\"controls\"><label>filter <input id=\"filter\" type=\"search\" placeholder=\"id, "
         "warning, "
      << "attribute\"></label><label><input id=\"warned\" type=\"checkbox\"> only subjects with "
         "warnings</label>"
      << "<span id=\"shown\"></span><span class=\"pager\"><button id=\"prev\">previous</button><span "
         "id=\"page\">"
      << "</span><button id=\"next\">next</button></span></div>\n"
      << "<table id=\"subjects\"><thead><tr id=\"head\"></tr></thead><tbody id=\"body\"></tbody></table>\n"
      << "<h2>Refused by the build</h2>\n<table id=\"refused-table\"><thead><tr><th>id</th><th>line</th>"
      << "<th>scan</th><th>why</th></tr></thead><tbody id=\"refused\"></tbody></table>\n"
      << (o.build_log ? ""
                      : "<p>No build log given: refused rows are listed from a build's JSON summary.</p>\n")
      << "<script type=\"application/json\" id=\"report-data\">" << script_json(data) << "</script>\n"
      << "<script>" << kScript << "</script>\n</body>\n</html>\n";
  return page.str();
}

//! The page written beside the output and then put in its place (an interrupt leaves no half page).
void write_page(const fs::path& output, const std::string& page) {
  const fs::path partial = output.string() + ".partial";
  const stream::PartialFile registration(partial);
  std::ofstream out(partial, std::ios::binary);
  out << page;
  out.close();
  if (!out) {
    std::error_code ec;
    fs::remove(partial, ec);
    throw FormatError(output.string(), "cannot write the report");
  }
  fs::rename(partial, output);
}

}  // namespace

ReportResult write_report(const ReportOptions& o, Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::string ext = o.output.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext != ".html" && ext != ".htm")
    throw InvalidInput(o.output.string() + ": the report is a page: name it *.html");
  if (o.thumbnail < 32 || o.thumbnail > 2048) throw InvalidInput("thumbnail size must be 32 to 2048 pixels");
  if (o.page_rows < 1 || o.page_rows > 100000) throw InvalidInput("rows per page must be 1 to 100000");
  stream::InputFiles inputs{{o.bank, "bank"}};
  if (o.build_log) inputs.add(*o.build_log, "build log");
  inputs.check_output(o.output, "`output`");
  ReportResult r;
  r.folder = o.output.parent_path() / (o.output.stem().string() + "_files");
  inputs.check_output(r.folder, "the thumbnail folder");

  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  const nlohmann::json refused = o.build_log ? refused_rows(*o.build_log) : nlohmann::json::array();
  const std::vector<std::string> ids = bank.list();
  if (o.thumbnails && !ids.empty()) fs::create_directories(r.folder);
  nlohmann::json subjects = nlohmann::json::array();
  progress.set_label("report", ids.size());
  for (const std::string& id : ids) {
    subjects.push_back(subject_row(bank, id, o, r, progress));
    progress.advance(1);
  }
  r.subjects = ids.size();
  r.refused = refused.size();
  const nlohmann::json data = {{"bank", o.bank.filename().string()},
                               {"subjects", subjects},
                               {"refused", refused},
                               {"page_rows", o.page_rows}};
  write_page(o.output, report_page(o, r, data));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace skinbank::pipeline

// The bank's HDF5 helpers (store/detail/bank_internal.h) and the opening of a bank file: access properties,
// identity checks, the clean-up of what failed writers left in /staging.
#include "store/detail/bank_internal.h"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <set>
#include <string_view>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "store/detail/bank_rows.h"
#include "store/detail/plain_summary.h"

namespace skinbank::store {

bool valid_subject_id(const std::string& id) {
  // "." and ".." name folders when an id becomes part of a path ({skin} in an output name).
  return detail::subject_name_characters(id) && id != "." && id != "..";
}

}  // namespace skinbank::store

namespace skinbank::store::detail {

bool subject_name_characters(const std::string& id) {
  if (id.empty() || id.size() > 128) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
  });
}

void require_valid_id(const std::string& id, const std::string& bank) {
  if (!valid_subject_id(id))
    throw StoreError("invalid subject id '" + id + "' for bank " + bank +
                     ": use 1 to 128 characters from A-Z a-z 0-9 _ . - (not . or ..)");
}

std::string utc_now_iso8601() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string subject_path(const std::string& id) { return "/subjects/" + id; }

void follow_links_read_only(hid_t lapl, hid_t loc, const Where& where) {
  check(H5Pset_elink_acc_flags(lapl, H5F_ACC_RDONLY), where, "prepare to open");
  PlistHandle fapl = reader_fapl(where);

  check(H5Pset_elink_fapl(lapl, fapl.get()), where, "prepare to open");
  const ssize_t size = H5Fget_name(loc, nullptr, 0);
  if (size <= 0) return;
  std::string name(std::size_t(size) + 1, '\0');
  if (H5Fget_name(loc, name.data(), name.size()) < 0) return;
  name.resize(std::size_t(size));
  const std::string folder = std::filesystem::path(name).parent_path().string();
  check(H5Pset_elink_prefix(lapl, folder.empty() ? "." : folder.c_str()), where, "prepare to open");
}

std::filesystem::path real_path(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::path real = std::filesystem::canonical(path, ec);
  return ec ? path : real;
}

PlistHandle link_access(hid_t loc, const Where& where) {
  PlistHandle lapl(H5Pcreate(H5P_LINK_ACCESS), where, "prepare to open");
  follow_links_read_only(lapl.get(), loc, where);
  return lapl;
}

bool link_exists(hid_t loc, const std::string& name, const Where& where) {
  PlistHandle lapl = link_access(loc, where);
  return check_tri(H5Lexists(loc, name.c_str(), lapl.get()), where, "look up") > 0;
}

std::optional<SubjectLink> subject_link(const OpenBank& b, const std::string& id) {
  const hid_t file = b.file.get();
  const std::string object = subject_path(id);
  const Where where = b.at(object);
  // /subjects is a group of this file and the link itself is not followed: no link access needed.
  if (check_tri(H5Lexists(file, object.c_str(), H5P_DEFAULT), where, "look up") <= 0)
    throw StoreError(b.name + ": subject '" + id + "' not found in the bank");
  H5L_info_t info{};
  check(H5Lget_info(file, object.c_str(), &info, H5P_DEFAULT), where, "look up");
  if (info.type != H5L_TYPE_EXTERNAL) return std::nullopt;
  std::vector<char> value(info.u.val_size + 1, '\0');
  check(H5Lget_val(file, object.c_str(), value.data(), value.size(), H5P_DEFAULT), where, "read the link");
  unsigned flags = 0;
  const char* target_file = nullptr;
  const char* target_object = nullptr;
  check(H5Lunpack_elink_val(value.data(), info.u.val_size, &flags, &target_file, &target_object), where,
        "read the link");
  if (!target_file || !target_object || std::string(target_object) != object)
    throw StoreError(b.name + ": " + object + " is an external link to something else than " + object +
                     " of another bank (damaged bank)");
  SubjectLink link;
  link.file = target_file;
  const std::filesystem::path stored(link.file);
  link.resolved = stored.is_absolute() ? stored : (b.real.parent_path() / stored).lexically_normal();
  return link;
}

AttributeHandle open_attribute(hid_t obj, const char* name, const Where& where) {
  const std::string what = std::string("read attribute '") + name + "' of";
  if (check_tri(H5Aexists(obj, name), where, what.c_str()) == 0)
    throw StoreError(where.file + ": " + where.object + " has no attribute '" + name +
                     "' (not a skinbank bank, or damaged)");
  return AttributeHandle(H5Aopen(obj, name, H5P_DEFAULT), where, what.c_str());
}

DatasetHandle open_dataset(hid_t parent, const std::string& name, const Where& where) {
  if (!link_exists(parent, name, where))
    throw StoreError(where.file + ": " + where.object + " is missing (damaged bank)");
  PlistHandle dapl(H5Pcreate(H5P_DATASET_ACCESS), where, "open dataset");
  check(H5Pset_chunk_cache(dapl.get(), kChunkCacheSlots, kChunkCacheBytes, 1.0), where, "open dataset");
  follow_links_read_only(dapl.get(), parent, where);
  DatasetHandle ds(H5Dopen2(parent, name.c_str(), dapl.get()), where, "open dataset");
  // HDF5 allocates a chunk's stored size before reading it, so stored bytes beyond the file are
  // refused up front (a damaged chunk index can ask for gigabytes). Only for banks opened read-only: a
  // writer's file can be shorter than what it has allocated until it is flushed. An opened file's
  // size is its real size (HDF5 refuses files shorter than their recorded end).
  unsigned intent = 0;
  const hid_t file = H5Iget_file_id(ds.get());
  hsize_t file_bytes = 0;
  const bool read_only = file >= 0 && H5Fget_intent(file, &intent) >= 0 && !(intent & H5F_ACC_RDWR) &&
                         H5Fget_filesize(file, &file_bytes) >= 0;
  if (file >= 0) H5Fclose(file);
  const hsize_t stored = H5Dget_storage_size(ds.get());
  if (read_only && stored > file_bytes)
    throw StoreError(where.file + ": dataset " + where.object + " claims " + std::to_string(stored) +
                     " stored bytes, more than the file's " + std::to_string(file_bytes) + " (damaged bank)");
  return ds;
}

void check_fully_stored(hid_t dataset, hsize_t rows, std::size_t row_bytes, const Where& where) {
  if (rows == 0) return;
  PlistHandle dcpl(H5Dget_create_plist(dataset), where, "inspect dataset");
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout == H5D_CHUNKED) {
    hsize_t chunk[8] = {};
    if (H5Pget_chunk(dcpl.get(), 8, chunk) < 1 || chunk[0] == 0)
      throw StoreError(where.file + ": dataset " + where.object +
                       " has an unreadable chunk layout (damaged bank)");
    DataspaceHandle space(H5Dget_space(dataset), where, "inspect dataset");
    hsize_t stored = 0;
    check(H5Dget_num_chunks(dataset, space.get(), &stored), where, "list the chunks of");
    const hsize_t needed = (rows - 1) / chunk[0] + 1;
    if (stored != needed)
      throw StoreError(where.file + ": dataset " + where.object + " declares " + std::to_string(rows) +
                       " rows in " + std::to_string(needed) + " chunks but " + std::to_string(stored) +
                       " are stored (damaged bank)");
  } else if (layout == H5D_CONTIGUOUS) {
    if (H5Dget_storage_size(dataset) / row_bytes < rows)
      throw StoreError(where.file + ": dataset " + where.object + " declares " + std::to_string(rows) +
                       " rows but stores fewer (damaged bank)");
  }
}

void write_string_dataset(hid_t parent, const std::string& name, const std::vector<std::string>& values,
                          const Where& where) {
  TypeHandle type = utf8_string_type(where);
  const hsize_t dims[1] = {values.size()};
  DataspaceHandle space(H5Screate_simple(1, dims, nullptr), where, "create dataset");
  DatasetHandle ds(
      H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), where,
      "create dataset");
  std::vector<const char*> pointers;
  pointers.reserve(values.size());
  for (const auto& v : values) pointers.push_back(v.c_str());
  if (!values.empty())
    check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()), where, "write");
}

std::vector<std::string> read_string_dataset(hid_t parent, const std::string& name, const Where& where) {
  DatasetHandle ds = open_dataset(parent, name, where);
  TypeHandle type(H5Dget_type(ds.get()), where, "read");
  DataspaceHandle space(H5Dget_space(ds.get()), where, "read");
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (H5Tget_class(type.get()) != H5T_STRING || H5Sget_simple_extent_ndims(space.get()) != 1 || n < 0 ||
      hsize_t(n) > kMaxWholeRows)
    throw StoreError(where.file + ": dataset " + where.object + " is not a list of strings (damaged bank)");
  std::vector<std::string> out;
  out.reserve(std::size_t(n));
  if (n == 0) return out;
  if (check_tri(H5Tis_variable_str(type.get()), where, "read") > 0) {
    // Each string's length comes from the file; none may be longer than a landmark name can be.
    check_vlen_lengths(ds.get(), std::uint64_t(n), kMaxStringBytes, where);
    PlistHandle dxpl = capped_vlen_transfer(kMaxStringBytes, where);
    std::vector<char*> pointers(std::size_t(n), nullptr);
    check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, dxpl.get(), pointers.data()), where, "read");
    for (char* p : pointers) out.emplace_back(p ? p : "");
    H5Dvlen_reclaim(type.get(), space.get(), dxpl.get(), pointers.data());
  } else {
    const std::size_t size = H5Tget_size(type.get());
    std::vector<char> buffer(size * std::size_t(n) + 1, '\0');
    check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()), where, "read");
    for (hssize_t i = 0; i < n; ++i) {
      const char* p = buffer.data() + std::size_t(i) * size;
      out.emplace_back(p, strnlen(p, size));
    }
  }
  return out;
}

GroupHandle create_group(hid_t parent, const std::optional<std::string>& name, const Where& where) {
  // Links stay in the group's object header (compact storage), which carries a checksum, up to 64 of
  // them. Past HDF5's default of 8 they would move to dense storage, a fractal heap whose direct blocks
  // have no checksum: one damaged byte there made HDF5 1.10 free a garbage pointer while iterating the
  // group (a 9-dataset `correction` group, `verify` crashed; BankReliability.RandomByteFlips...).
  PlistHandle gcpl(H5Pcreate(H5P_GROUP_CREATE), where, "prepare to create group");
  check(H5Pset_link_phase_change(gcpl.get(), 64, 48), where, "prepare to create group");
  const hid_t id = name ? H5Gcreate2(parent, name->c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT)
                        : H5Gcreate_anon(parent, gcpl.get(), H5P_DEFAULT);
  return GroupHandle(id, where, "create group");
}

GroupHandle open_group(hid_t parent, const std::string& name, const Where& where) {
  PlistHandle lapl = link_access(parent, where);
  return GroupHandle(H5Gopen2(parent, name.c_str(), lapl.get()), where, "open group");
}

std::vector<std::string> link_names(hid_t group, const Where& where) {
  std::vector<std::string> names;
  auto callback = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  check(H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, nullptr, callback, &names), where, "list");
  return names;
}

void check_finite(std::span<const Vec3f> points, const std::string& what) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!is_finite(points[i])) throw InvalidInput(what + ": point " + std::to_string(i) + " is not finite");
}

void check_indices(std::span<const Tri> faces, std::uint64_t vertex_count, const std::string& what,
                   std::uint64_t first) {
  for (std::size_t i = 0; i < faces.size(); ++i)
    for (std::uint32_t v : faces[i])
      if (v >= vertex_count)
        throw InvalidInput(what + ": triangle " + std::to_string(first + i) + " uses vertex " +
                           std::to_string(v) + " of " + std::to_string(vertex_count));
}

std::optional<std::string> summary_text(const SubjectInfo& i) {
  const Similarity& t = i.to_scan;
  const nlohmann::json j = {{"id", i.id},
                            {"source_file", i.source_file},
                            {"source_hash", i.source_hash},
                            {"vertex_count", i.vertex_count},
                            {"triangle_count", i.triangle_count},
                            {"mapped_count", i.mapped_count},
                            {"covered_count", i.covered_count},
                            {"base_loop_levels", i.base_loop_levels},
                            {"domain_levels", i.domain_levels},
                            {"fit_rms", json_number(i.fit_rms)},
                            {"fit_max", json_number(i.fit_max)},
                            {"parameters", i.parameters_json},
                            {"tool_version", i.tool_version},
                            {"created_utc", i.created_utc},
                            {"to_scan_scale", json_number(t.scale)},
                            {"to_scan_rotation", t.rotation},
                            {"to_scan_translation", t.translation},
                            {"fit_quality", json_number(i.fit_quality)},
                            {"fit_coverage", json_number(i.fit_coverage)},
                            {"landmark_residual", json_number(i.landmark_residual)},
                            {"detection_score", json_number(i.detection_score)},
                            {"landmark_method", i.landmark_method},
                            {"forced", i.forced},
                            {"texture_file", i.texture_file},
                            {"texture_source", i.texture_source},
                            {"texture_hash", i.texture_source.empty() ? "" : i.texture_hash}};
  // JSON has no infinities (and arrays here hold no nulls): such info is read from its attributes.
  const auto finite = [](double v) { return std::isfinite(v); };
  if (!std::all_of(t.rotation.begin(), t.rotation.end(), finite) ||
      !std::all_of(t.translation.begin(), t.translation.end(), finite))
    return std::nullopt;
  for (const auto& [key, value] : j.items())
    if (value.is_number_float() && !std::isfinite(value.get<double>())) return std::nullopt;
  try {
    return j.dump();
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;  // not UTF-8
  }
}

std::string info_difference(const SubjectInfo& a, const SubjectInfo& b) {
  const auto same = [](double x, double y) {
    return (std::isnan(x) && std::isnan(y)) || std::memcmp(&x, &y, sizeof x) == 0;
  };
  const auto same_all = [&](const auto& x, const auto& y) {
    return std::equal(x.begin(), x.end(), y.begin(), y.end(), same);
  };
  const std::pair<const char*, bool> fields[] = {
      {"id", a.id == b.id},
      {"source_file", a.source_file == b.source_file},
      {"source_hash", a.source_hash == b.source_hash},
      {"vertex_count", a.vertex_count == b.vertex_count},
      {"triangle_count", a.triangle_count == b.triangle_count},
      {"mapped_count", a.mapped_count == b.mapped_count},
      {"covered_count", a.covered_count == b.covered_count},
      {"base_loop_levels", a.base_loop_levels == b.base_loop_levels},
      {"domain_levels", a.domain_levels == b.domain_levels},
      {"fit_rms", same(a.fit_rms, b.fit_rms)},
      {"fit_max", same(a.fit_max, b.fit_max)},
      {"parameters", a.parameters_json == b.parameters_json},
      {"tool_version", a.tool_version == b.tool_version},
      {"created_utc", a.created_utc == b.created_utc},
      {"to_scan_scale", same(a.to_scan.scale, b.to_scan.scale)},
      {"to_scan_rotation", same_all(a.to_scan.rotation, b.to_scan.rotation)},
      {"to_scan_translation", same_all(a.to_scan.translation, b.to_scan.translation)},
      {"fit_quality", same(a.fit_quality, b.fit_quality)},
      {"fit_coverage", same(a.fit_coverage, b.fit_coverage)},
      {"landmark_residual", same(a.landmark_residual, b.landmark_residual)},
      {"detection_score", same(a.detection_score, b.detection_score)},
      {"landmark_method", a.landmark_method == b.landmark_method},
      {"forced", a.forced == b.forced},
      {"texture_file", a.texture_file == b.texture_file},
      {"texture_source", a.texture_source == b.texture_source},
      {"texture_hash", a.texture_hash == b.texture_hash}};
  for (const auto& [name, equal] : fields)
    if (!equal) return name;
  return {};
}

std::optional<SubjectInfo> parse_summary(const std::string& text) {
  // The plain form summary_text() writes is read directly, any other text with nlohmann (which gives
  // what the plain reader gives where both read a text).
  if (std::optional<SubjectInfo> plain = parse_plain_summary(text)) return plain;
  return parse_summary_json(text);
}

std::optional<SubjectInfo> parse_summary_json(const std::string& text) {
  // A summary is flat: anything nested deeper is not one (and is not parsed to its end).
  nlohmann::json j;
  try {
    j = parse_json(text, "summary", 2);
  } catch (const FormatError&) {
    return std::nullopt;
  }
  if (!j.is_object()) return std::nullopt;
  const auto real = [](const nlohmann::json& v) { return v.is_null() ? double(NAN) : v.get<double>(); };
  try {
    SubjectInfo i;
    i.id = j.at("id").get<std::string>();
    i.source_file = j.at("source_file").get<std::string>();
    i.source_hash = j.at("source_hash").get<std::string>();
    i.vertex_count = j.at("vertex_count").get<std::uint64_t>();
    i.triangle_count = j.at("triangle_count").get<std::uint64_t>();
    i.mapped_count = j.at("mapped_count").get<std::uint64_t>();
    i.covered_count = j.at("covered_count").get<std::uint64_t>();
    i.base_loop_levels = j.at("base_loop_levels").get<std::uint32_t>();
    i.domain_levels = j.at("domain_levels").get<std::uint32_t>();
    i.fit_rms = real(j.at("fit_rms"));
    i.fit_max = real(j.at("fit_max"));
    i.parameters_json = j.at("parameters").get<std::string>();
    i.tool_version = j.at("tool_version").get<std::string>();
    i.created_utc = j.at("created_utc").get<std::string>();
    i.to_scan.scale = real(j.at("to_scan_scale"));
    i.to_scan.rotation = j.at("to_scan_rotation").get<std::array<double, 9>>();
    i.to_scan.translation = j.at("to_scan_translation").get<std::array<double, 3>>();
    i.fit_quality = real(j.at("fit_quality"));
    i.fit_coverage = real(j.at("fit_coverage"));
    i.landmark_residual = real(j.at("landmark_residual"));
    i.detection_score = real(j.at("detection_score"));
    i.landmark_method = j.at("landmark_method").get<std::string>();
    i.forced = j.at("forced").get<bool>();
    i.texture_file = j.at("texture_file").get<std::string>();
    i.texture_source = j.at("texture_source").get<std::string>();
    i.texture_hash = j.at("texture_hash").get<std::string>();
    if (i.mapped_count > i.vertex_count || i.covered_count > i.vertex_count) return std::nullopt;
    return i;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

void write_info(hid_t group, const SubjectInfo& info, const Where& where) {
  write_string_attribute(group, "id", info.id, where);
  write_string_attribute(group, "source_file", info.source_file, where);
  write_string_attribute(group, "source_hash", info.source_hash, where);
  write_scalar_attribute<std::uint64_t>(group, "vertex_count", info.vertex_count, where);
  write_scalar_attribute<std::uint64_t>(group, "triangle_count", info.triangle_count, where);
  write_scalar_attribute<std::uint64_t>(group, "mapped_count", info.mapped_count, where);
  write_scalar_attribute<std::uint64_t>(group, "covered_count", info.covered_count, where);
  write_scalar_attribute<std::uint32_t>(group, "base_loop_levels", info.base_loop_levels, where);
  write_scalar_attribute<std::uint32_t>(group, "domain_levels", info.domain_levels, where);
  write_scalar_attribute<double>(group, "fit_rms", info.fit_rms, where);
  write_scalar_attribute<double>(group, "fit_max", info.fit_max, where);
  write_string_attribute(group, "parameters", info.parameters_json, where);
  write_string_attribute(group, "tool_version", info.tool_version, where);
  write_string_attribute(group, "created_utc", info.created_utc, where);
  write_scalar_attribute<double>(group, "to_scan_scale", info.to_scan.scale, where);
  write_numeric_attribute<double>(group, "to_scan_rotation", info.to_scan.rotation.data(), {3, 3}, where);
  write_numeric_attribute<double>(group, "to_scan_translation", info.to_scan.translation.data(), {3}, where);
  write_scalar_attribute<double>(group, "fit_quality", info.fit_quality, where);
  write_scalar_attribute<double>(group, "fit_coverage", info.fit_coverage, where);
  write_scalar_attribute<double>(group, "landmark_residual", info.landmark_residual, where);
  write_scalar_attribute<double>(group, "detection_score", info.detection_score, where);
  write_string_attribute(group, "landmark_method", info.landmark_method, where);
  write_scalar_attribute<std::uint8_t>(group, "forced", info.forced ? 1 : 0, where);
  if (!info.texture_file.empty()) write_string_attribute(group, "texture_file", info.texture_file, where);
  if (!info.texture_source.empty()) {
    write_string_attribute(group, "texture_source", info.texture_source, where);
    write_string_attribute(group, "texture_hash", info.texture_hash, where);
  }
  // Last: the same fields in one attribute, which a reader of many subjects reads instead of all of
  // them. A value JSON cannot carry (text that is not UTF-8) leaves it out, and readers fall back.
  const std::optional<std::string> summary = summary_text(info);
  if (summary)
    write_string_attribute(group, kSummaryAttribute, *summary, where);
  else if (has_attribute(group, kSummaryAttribute, where))
    check(H5Adelete(group, kSummaryAttribute), where, "remove attribute of");
}

bool has_attribute(hid_t obj, const char* name, const Where& where) {
  return check_tri(H5Aexists(obj, name), where, "look up an attribute of") > 0;
}

SubjectInfo read_info(hid_t group, const Where& where) {
  // The summary, when it is there and names the subject its id attribute names: a tool that changed
  // the id (a rename) without knowing of the summary left one that names the old id.
  if (const std::optional<std::string> summary =
          read_string_attribute_if_present(group, kSummaryAttribute, where)) {
    const std::optional<SubjectInfo> info = parse_summary(*summary);
    if (info && info->id == read_string_attribute_if_present(group, "id", where)) return *info;
  }
  return read_info_attributes(group, where);
}

SubjectInfo read_info_attributes(hid_t group, const Where& where) {
  SubjectInfo info;
  info.id = read_string_attribute(group, "id", where);
  info.source_file = read_string_attribute(group, "source_file", where);
  info.source_hash = read_string_attribute(group, "source_hash", where);
  info.vertex_count = read_scalar_attribute<std::uint64_t>(group, "vertex_count", where);
  info.triangle_count = read_scalar_attribute<std::uint64_t>(group, "triangle_count", where);
  info.mapped_count = read_scalar_attribute<std::uint64_t>(group, "mapped_count", where);
  info.covered_count = read_scalar_attribute<std::uint64_t>(group, "covered_count", where);
  info.base_loop_levels = read_scalar_attribute<std::uint32_t>(group, "base_loop_levels", where);
  info.domain_levels = read_scalar_attribute<std::uint32_t>(group, "domain_levels", where);
  info.fit_rms = read_scalar_attribute<double>(group, "fit_rms", where);
  info.fit_max = read_scalar_attribute<double>(group, "fit_max", where);
  info.parameters_json = read_string_attribute(group, "parameters", where);
  info.tool_version = read_string_attribute(group, "tool_version", where);
  info.created_utc = read_string_attribute(group, "created_utc", where);
  info.to_scan.scale = read_scalar_attribute<double>(group, "to_scan_scale", where);
  read_numeric_attribute<double>(group, "to_scan_rotation", info.to_scan.rotation.data(), 9, where);
  read_numeric_attribute<double>(group, "to_scan_translation", info.to_scan.translation.data(), 3, where);
  // The fit-quality attributes are absent from subjects stored before they existed.
  if (has_attribute(group, "fit_quality", where)) {
    info.fit_quality = read_scalar_attribute<double>(group, "fit_quality", where);
    info.fit_coverage = read_scalar_attribute<double>(group, "fit_coverage", where);
    info.landmark_residual = read_scalar_attribute<double>(group, "landmark_residual", where);
    info.detection_score = read_scalar_attribute<double>(group, "detection_score", where);
    info.landmark_method = read_string_attribute(group, "landmark_method", where);
    info.forced = read_scalar_attribute<std::uint8_t>(group, "forced", where) != 0;
  }
  if (has_attribute(group, "texture_file", where))
    info.texture_file = read_string_attribute(group, "texture_file", where);
  if (has_attribute(group, "texture_source", where)) {
    info.texture_source = read_string_attribute(group, "texture_source", where);
    info.texture_hash = read_string_attribute(group, "texture_hash", where);
  }
  if (info.mapped_count > info.vertex_count || info.covered_count > info.vertex_count)
    throw StoreError(where.file + ": " + where.object +
                     " has mapped_count or covered_count above vertex_count (damaged bank)");
  return info;
}

PlistHandle writer_fapl(const Where& where) {
  PlistHandle fapl(H5Pcreate(H5P_FILE_ACCESS), where, "prepare to open");
  H5AC_cache_config_t config{};
  config.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  check(H5Pget_mdc_config(fapl.get(), &config), where, "prepare to open");
  config.evictions_enabled = false;
  config.incr_mode = H5C_incr__off;
  config.flash_incr_mode = H5C_flash_incr__off;
  config.decr_mode = H5C_decr__off;
  config.set_initial_size = true;
  config.min_size = 1u << 20;
  config.initial_size = 32u << 20;
  config.max_size = 128u << 20;  // H5C__MAX_MAX_CACHE_SIZE; without evictions it is not a hard bound
  check(H5Pset_mdc_config(fapl.get(), &config), where, "prepare to open");
  // Object headers v2 (with checksums), compact/dense link storage; readable by HDF5 >= 1.8.
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), where, "prepare to open");
  // HDF5's own lock (an flock on the .h5 itself, held while open) is off: the sidecar writer lock
  // excludes other writers, readers must not be blocked by a writer, and HDF5 refuses to open one
  // file twice in a process with different locking settings (a reader beside a writer).
  check(H5Pset_file_locking(fapl.get(), false, true), where, "prepare to open");
  return fapl;
}

PlistHandle reader_fapl(const Where& where) {
  PlistHandle fapl(H5Pcreate(H5P_FILE_ACCESS), where, "prepare to open");
  check(H5Pset_file_locking(fapl.get(), false, true), where, "prepare to open");
  // A reader that walks every subject (list, center, export) touches each subject's object header
  // and attribute heap once: HDF5's adaptive cache would grow towards its 32 MiB maximum keeping
  // them, so it is held small; a subject's own reads need little metadata at a time.
  H5AC_cache_config_t config{};
  config.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  check(H5Pget_mdc_config(fapl.get(), &config), where, "prepare to open");
  config.set_initial_size = true;
  config.initial_size = kReaderCacheBytes;
  config.min_size = std::min<std::size_t>(config.min_size, kReaderCacheBytes);
  config.max_size = kReaderCacheBytes;
  check(H5Pset_mdc_config(fapl.get(), &config), where, "prepare to open");
  return fapl;
}

void validate_template(const TemplateRecord& tmpl, const std::string& bank) {
  const std::string what = "template for bank " + bank;
  check_finite(tmpl.mesh.vertices, what);
  check_indices(tmpl.mesh.faces, tmpl.mesh.vertices.size(), what);
  if (tmpl.landmark_names.size() != tmpl.landmark_vertices.size())
    throw InvalidInput(what + ": " + std::to_string(tmpl.landmark_names.size()) + " landmark names but " +
                       std::to_string(tmpl.landmark_vertices.size()) + " landmark vertices");
  for (std::uint32_t v : tmpl.landmark_vertices)
    if (v >= tmpl.mesh.vertices.size())
      throw InvalidInput(what + ": landmark vertex " + std::to_string(v) + " is not a template vertex");
  for (std::uint32_t f : tmpl.mouth_closure)
    if (f >= tmpl.mesh.faces.size())
      throw InvalidInput(what + ": mouth closure face " + std::to_string(f) + " is not a template face");
}

void check_bank_identity(hid_t file, const std::string& name) {
  const Where where{name, "/"};
  if (check_tri(H5Aexists(file, "format"), where, "read attribute 'format' of") == 0)
    throw StoreError(name + " is an HDF5 file but not a skinbank bank (no root attribute 'format')");
  const std::string format = read_string_attribute(file, "format", where);
  if (format != kFormatName)
    throw StoreError(name + " is an HDF5 file but not a skinbank bank (format is '" + format +
                     "', expected '" + kFormatName + "')");
  const auto version = read_scalar_attribute<std::int32_t>(file, "layout_version", where);
  if (version > kLayoutVersion)
    throw StoreError("bank " + name + " has layout_version " + std::to_string(version) +
                     ", newer than this skinbank reads (" + std::to_string(kLayoutVersion) +
                     "); upgrade skinbank");
  if (version < 1)
    throw StoreError("bank " + name + " has an invalid layout_version " + std::to_string(version));
  for (const char* group : {"template", "subjects"})
    if (!link_exists(file, group, where))
      throw StoreError("bank " + name + " is damaged: /" + group + " is missing");
}

namespace {

//! Parses "<id>.<pid>.old" (a subject moved aside by a replacing commit) into id; empty otherwise.
std::string replaced_subject_id(const std::string& staging_name) {
  constexpr std::string_view suffix = ".old";
  if (staging_name.size() <= suffix.size() || !staging_name.ends_with(suffix)) return {};
  std::string rest = staging_name.substr(0, staging_name.size() - suffix.size());
  const auto dot = rest.rfind('.');
  if (dot == std::string::npos || dot + 1 == rest.size()) return {};
  if (!std::all_of(rest.begin() + long(dot) + 1, rest.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return {};
  return rest.substr(0, dot);
}

}  // namespace

void clean_staging(OpenBank& bank) {
  const hid_t file = bank.file.get();
  const Where where = bank.at("/staging");
  if (!link_exists(file, "staging", where)) {
    create_group(file, "staging", where);
    bank.flush_durable("/staging");
    return;
  }
  std::vector<std::string> leftovers;
  try {
    GroupHandle staging = open_group(file, "staging", where);
    leftovers = link_names(staging.get(), where);
  } catch (const StoreError&) {
    // A damaged /staging (torn by a crash during a flush) holds nothing a reader needs: drop it whole.
    check(H5Ldelete(file, "staging", H5P_DEFAULT), where, "remove damaged");
    create_group(file, "staging", where);
    bank.flush_durable("/staging");
    return;
  }
  if (leftovers.empty()) return;
  for (const std::string& name : leftovers) {
    const std::string from = "/staging/" + name;
    const std::string id = replaced_subject_id(name);
    if (!id.empty() && valid_subject_id(id) && !link_exists(file, subject_path(id), where)) {
      check(H5Lmove(file, from.c_str(), file, subject_path(id).c_str(), H5P_DEFAULT, H5P_DEFAULT),
            bank.at(from), "restore");
    } else if (H5Ldelete(file, from.c_str(), H5P_DEFAULT) < 0) {
      // A leftover whose flush a crash tore can point past the file's end of allocation. Removing a
      // link adjusts its object's header, which is not there, and the next objects will be allocated
      // at that very address: so /staging is set aside whole, never to be removed by name
      // (readers and verify skip it, compact leaves it behind), and a new one made.
      H5Eclear2(H5E_DEFAULT);
      std::string aside = "staging.damaged." + std::to_string(::getpid());
      for (int n = 1; link_exists(file, aside, where); ++n)
        aside = "staging.damaged." + std::to_string(::getpid()) + "." + std::to_string(n);
      check(H5Lmove(file, "staging", file, aside.c_str(), H5P_DEFAULT, H5P_DEFAULT), where, "set aside");
      create_group(file, "staging", where);
      break;
    }
  }
  // Flush before any new raw data: HDF5 may hand the freed space to the next subject's chunks, and
  // the on-disk metadata must not point there any more (docs/bank-format.md).
  bank.flush_durable("/staging");
}

std::shared_ptr<OpenBank> open_file(const std::filesystem::path& path, OpenMode mode, WriterLock lock) {
  silence_hdf5_errors();
  auto bank = std::make_shared<OpenBank>();
  bank->path = path;
  bank->name = path.string();
  bank->mode = mode;
  bank->lock = std::move(lock);
  const Where where = bank->at("");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw StoreError("bank " + bank->name + " does not exist");
  if (!std::filesystem::is_regular_file(path, ec))
    throw StoreError("bank " + bank->name + " is not a regular file");
  if (mode == OpenMode::ReadWrite && !bank->lock.held()) bank->lock = WriterLock::acquire(path);
  if (mode == OpenMode::ReadWrite) bank->lock.lock_bank_file(path);  // a bank created since acquire()
  bank->real = real_path(path);

  PlistHandle fapl = mode == OpenMode::ReadWrite ? writer_fapl(where) : reader_fapl(where);
  const hid_t id =
      H5Fopen(bank->real.c_str(), mode == OpenMode::ReadWrite ? H5F_ACC_RDWR : H5F_ACC_RDONLY, fapl.get());
  if (id < 0) {
    std::string why;
    try {
      fail(where, "open bank");
    } catch (const StoreError& e) {
      why = e.what();
    }
    if (H5Fis_hdf5(bank->name.c_str()) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      throw StoreError(bank->name + " is not a skinbank bank: it is not an HDF5 file");
    }
    if (why.find("unable to lock file") != std::string::npos)
      throw StoreError("bank " + bank->name + " is locked by another HDF5 program (" + why + ")");
    throw StoreError(why);
  }
  bank->file = FileHandle(id, where, "open bank");
  check_bank_identity(bank->file.get(), bank->name);
  if (mode == OpenMode::ReadWrite) {
    // The flush cuts off what a killed writer left past the end of allocation (its chunks, the
    // preallocated slack) before the end is held, so that space is written over, not kept.
    check(H5Fflush(bank->file.get(), H5F_SCOPE_GLOBAL), where, "flush");
    bank->hold_end_of_allocation(where);
    clean_staging(*bank);
  }
  return bank;
}

}  // namespace skinbank::store::detail

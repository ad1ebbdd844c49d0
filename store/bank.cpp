// The skin bank on the HDF5 C API. Layout and crash-safety argument: docs/bank-format.md.
// The Bank: opening, the template, subjects listed, read and removed; the consistency checks of the
// records a subject holds (store/bank.h).
#include "store/bank.h"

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

#include "store/detail/bank_rows.h"

namespace skinbank::store {

using namespace detail;

namespace detail {

std::string landmark_problem(const LandmarkRecord& l) {
  if (l.names.size() != l.positions.size())
    return std::to_string(l.names.size()) + " names but " + std::to_string(l.positions.size()) + " positions";
  for (std::size_t i = 0; i < l.positions.size(); ++i)
    if (!is_finite(l.positions[i])) return "position of '" + l.names[i] + "' is not finite";
  if (!l.image_points.empty() && l.image_points.size() != 68) return "the image points are not 68";
  if (l.image_hit.size() != l.image_points.size())
    return "the image points and their hit flags differ in count";
  for (std::size_t i = 0; i < l.image_points.size(); ++i)
    if (!is_finite(l.image_points[i]) || l.image_hit[i] > 1)
      return "image point " + std::to_string(i) + " is not valid";
  return {};
}

TemplateRecord read_template(const OpenBank& b) {
  const Where where = b.at("/template");
  GroupHandle group = open_group(b.file.get(), "template", where);
  TemplateRecord t;
  t.source = read_string_attribute(group.get(), "source", where);
  t.mesh.vertices = read_whole<Vec3f, float>(group.get(), "vertices", 3, b.at("/template/vertices"));
  t.mesh.faces = read_whole<Tri, std::uint32_t>(group.get(), "faces", 3, b.at("/template/faces"));
  t.landmark_names = read_string_dataset(group.get(), "landmark_names", b.at("/template/landmark_names"));
  t.landmark_vertices = read_whole<std::uint32_t, std::uint32_t>(group.get(), "landmark_vertices", 1,
                                                                 b.at("/template/landmark_vertices"));
  if (link_exists(group.get(), "mouth_closure", where))
    t.mouth_closure = read_whole<std::uint32_t, std::uint32_t>(group.get(), "mouth_closure", 1,
                                                               b.at("/template/mouth_closure"));
  try {
    validate_template(t, b.name);
  } catch (const InvalidInput& e) {
    throw StoreError(std::string(e.what()) + " (damaged bank)");
  }
  return t;
}

bool same_template(const TemplateRecord& a, const TemplateRecord& b) {
  const auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0;
  };
  return same(a.mesh.vertices, b.mesh.vertices) && same(a.mesh.faces, b.mesh.faces) &&
         a.landmark_names == b.landmark_names && same(a.landmark_vertices, b.landmark_vertices);
}

std::string linked_bank_problem(const OpenBank& b, const SubjectLink& link) {
  struct stat st {};
  if (::stat(link.resolved.c_str(), &st) != 0) return "which does not exist";
  // A FIFO or a device would block or never end when HDF5 opens it.
  if (!S_ISREG(st.st_mode)) return "which is not a regular file";
  const std::string key = link.resolved.string() + "\n" + std::to_string(st.st_dev) + ":" +
                          std::to_string(st.st_ino) + ":" + std::to_string(st.st_size) + ":" +
                          std::to_string(st.st_mtim.tv_sec) + "." + std::to_string(st.st_mtim.tv_nsec);
  if (const auto known = b.linked_banks.find(key); known != b.linked_banks.end()) return known->second;
  std::string problem;
  try {
    // Another template would give the subject's skin tuples another domain: geometry that looks right
    // and is not.
    const std::shared_ptr<OpenBank> other = open_file(link.resolved, OpenMode::ReadOnly, WriterLock{});
    if (!b.own_template) b.own_template = read_template(b);
    if (!same_template(*b.own_template, read_template(*other)))
      problem = "which has another template than this bank";
  } catch (const Error& e) {
    problem = std::string("which cannot be opened: ") + e.what();
  }
  b.linked_banks.emplace(key, problem);
  return problem;
}

GroupHandle open_subject_group(const OpenBank& b, const std::string& id) {
  require_valid_id(id, b.name);
  const Where where = b.at(subject_path(id));
  const std::optional<SubjectLink> link = subject_link(b, id);
  // A group of this file: no link to follow, so no link access list to make.
  if (!link)
    return GroupHandle(H5Gopen2(b.file.get(), subject_path(id).c_str(), H5P_DEFAULT), where, "open group");
  if (const std::string problem = linked_bank_problem(b, *link); !problem.empty())
    throw StoreError(b.name + ": subject '" + id + "' is a link into " + link->resolved.string() + ", " +
                     problem);
  try {
    return open_group(b.file.get(), subject_path(id), where);
  } catch (const StoreError& e) {
    throw StoreError(b.name + ": subject '" + id + "' is a link into " + link->resolved.string() +
                     ", which cannot be opened: " + e.what());
  }
}

std::string unmapped_row_problem(std::uint8_t covered, std::uint32_t cluster, std::uint64_t clusters,
                                 std::uint64_t row) {
  if (covered > 1) return "unmapped_covered row " + std::to_string(row) + " is not 0 or 1";
  if (cluster != CorrectionRecord::kOutside && cluster >= clusters)
    return "unmapped_cluster row " + std::to_string(row) + " names a cluster out of range";
  if ((cluster == CorrectionRecord::kOutside) == (covered == 1))
    return "unmapped_cluster row " + std::to_string(row) + " disagrees with unmapped_covered";
  return {};
}

std::string correction_problem(const CorrectionRecord& c, std::uint64_t vertex_count, std::uint64_t unmapped,
                               std::uint64_t domain_triangles, bool deferred) {
  const std::size_t centers = c.center_vertex.size();
  if (!deferred && (c.unmapped_covered.size() != unmapped || c.unmapped_cluster.size() != unmapped))
    return "unmapped_covered/unmapped_cluster have " + std::to_string(c.unmapped_covered.size()) + "/" +
           std::to_string(c.unmapped_cluster.size()) + " rows, expected " + std::to_string(unmapped);
  if (c.center_position.size() != centers || c.center_tuple.size() != centers)
    return "center_vertex, center_position and center_triangle/center_uvd differ in length";
  if (c.cluster_start.empty() || c.cluster_start.front() != 0 ||
      c.cluster_start.back() != c.cluster_centers.size())
    return "cluster_start does not run from 0 to the length of cluster_centers";
  for (std::size_t i = 1; i < c.cluster_start.size(); ++i)
    if (c.cluster_start[i] < c.cluster_start[i - 1])
      return "cluster_start decreases at row " + std::to_string(i);
  const std::uint64_t clusters = c.cluster_start.size() - 1;
  for (std::size_t i = 0; i < (deferred ? 0 : unmapped); ++i)
    if (std::string p = unmapped_row_problem(c.unmapped_covered[i], c.unmapped_cluster[i], clusters, i);
        !p.empty())
      return p;
  for (std::uint32_t r : c.cluster_centers)
    if (r >= centers) return "cluster_centers holds a row out of range";
  for (std::uint32_t r : c.outside_centers)
    if (r >= centers) return "outside_centers holds a row out of range";
  for (std::size_t i = 0; i < centers; ++i) {
    if (c.center_vertex[i] >= vertex_count || (i > 0 && c.center_vertex[i] <= c.center_vertex[i - 1]))
      return "center_vertex row " + std::to_string(i) + " is out of range or not increasing";
    const SkinTuple& t = c.center_tuple[i];
    if (!t.mapped() || (domain_triangles > 0 && t.triangle >= domain_triangles))
      return "center_triangle row " + std::to_string(i) + " is not a domain triangle";
    if (!std::isfinite(t.u) || !std::isfinite(t.v) || !std::isfinite(t.d) || !is_finite(c.center_position[i]))
      return "center row " + std::to_string(i) + " is not finite";
  }
  return {};
}

std::string two_stage_problem(const TwoStageRecord& t, std::uint64_t base_domain_triangles) {
  const std::size_t n = t.simplified.vertices.size();
  if (t.levels > 3) return "levels " + std::to_string(t.levels) + " is outside [0, 3]";
  if (t.tuples.size() != n) return "simplified tuples and vertices differ in length";
  if (t.simplified.faces.empty()) return "the simplified model has no faces";
  for (const Tri& f : t.simplified.faces)
    for (std::uint32_t i : f)
      if (i >= n) return "a simplified face index is out of range";
  std::uint64_t unmapped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_finite(t.simplified.vertices[i]))
      return "simplified vertex " + std::to_string(i) + " is not finite";
    const SkinTuple& s = t.tuples[i];
    if (!s.mapped()) {
      ++unmapped;
    } else if ((base_domain_triangles > 0 && s.triangle >= base_domain_triangles) || !std::isfinite(s.u) ||
               !std::isfinite(s.v) || !std::isfinite(s.d)) {
      return "simplified tuple " + std::to_string(i) + " is out of range or not finite";
    }
  }
  const std::string c = correction_problem(t.correction, n, unmapped, base_domain_triangles);
  return c.empty() ? c : "correction: " + c;
}

}  // namespace detail

// --- Bank ----------------------------------------------------------------------------------------

Bank::Bank(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Bank::~Bank() = default;
Bank::Bank(Bank&&) noexcept = default;
Bank& Bank::operator=(Bank&&) noexcept = default;

WriteLock::WriteLock(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WriteLock::~WriteLock() = default;
WriteLock::WriteLock(WriteLock&&) noexcept = default;
WriteLock& WriteLock::operator=(WriteLock&&) noexcept = default;
std::filesystem::path WriteLock::lock_file(const std::filesystem::path& bank) {
  return WriterLock::lock_file_of(bank);
}
WriteLock WriteLock::acquire(const std::filesystem::path& bank) {
  return WriteLock(std::make_unique<Impl>(Impl{WriterLock::acquire(bank), bank}));
}

Bank Bank::open(const std::filesystem::path& path, OpenMode mode) {
  return Bank(std::make_unique<Impl>(Impl{open_file(path, mode, WriterLock{})}));
}

Bank Bank::open(const std::filesystem::path& path, WriteLock lock) {
  if (!lock.impl_ || lock.impl_->bank != path)
    throw InvalidInput("bank " + path.string() + ": the write lock given was taken for another bank");
  return Bank(
      std::make_unique<Impl>(Impl{open_file(path, OpenMode::ReadWrite, std::move(lock.impl_->lock))}));
}

const std::filesystem::path& Bank::path() const { return impl_->bank->path; }

TemplateRecord Bank::read_template() const {
  silence_hdf5_errors();
  return detail::read_template(*impl_->bank);
}

std::vector<std::string> Bank::list() const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_group(b.file.get(), "subjects", b.at("/subjects"));
  std::vector<std::string> ids = link_names(group.get(), b.at("/subjects"));
  std::sort(ids.begin(), ids.end());
  return ids;
}

bool Bank::contains(const std::string& id) const {
  silence_hdf5_errors();
  if (!valid_subject_id(id)) return false;
  const OpenBank& b = *impl_->bank;
  return link_exists(b.file.get(), subject_path(id), b.at(subject_path(id)));
}

SubjectInfo Bank::info(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  return read_info(group.get(), b.at(subject_path(id)));
}

std::vector<Vec3f> Bank::base_vertices(const std::string& id) const {
  silence_hdf5_errors();
  const OpenBank& b = *impl_->bank;
  GroupHandle group = open_subject_group(b, id);
  return read_whole<Vec3f, float>(group.get(), "base/vertices", 3, b.at(subject_path(id) + "/base/vertices"));
}

LandmarkRecord Bank::landmarks(const std::string& id) const {
  LandmarkRecord l;
  const OpenBank& b = *impl_->bank;
  const std::string object = subject_path(id);
  const auto at = [&](const char* name) { return b.at(object + "/landmarks" + name); };
  GroupHandle subject = open_subject_group(b, id);
  if (!link_exists(subject.get(), "landmarks", at(""))) return l;
  GroupHandle group = open_group(subject.get(), "landmarks", at(""));
  l.names = read_string_dataset(group.get(), "names", at("/names"));
  l.positions = read_whole<Vec3f, float>(group.get(), "positions", 3, at("/positions"));
  if (link_exists(group.get(), "image_points", at(""))) {
    l.image_points = read_whole<Vec3f, float>(group.get(), "image_points", 3, at("/image_points"));
    l.image_hit = read_whole<std::uint8_t, std::uint8_t>(group.get(), "image_hit", 1, at("/image_hit"));
  }
  if (const std::string problem = landmark_problem(l); !problem.empty())
    throw StoreError(b.name + ": " + object + "/landmarks: " + problem + " (damaged bank)");
  return l;
}

void Bank::remove(const std::string& id) {
  silence_hdf5_errors();
  OpenBank& b = *impl_->bank;
  if (b.mode != OpenMode::ReadWrite)
    throw StoreError("bank " + b.name + " is open read-only; cannot remove '" + id + "'");
  if (!subject_name_characters(id)) require_valid_id(id, b.name);  // ".." of an older bank can go
  // A link goes without opening the bank it points into, which may be gone or broken.
  if (!subject_link(b, id)) open_group(b.file.get(), subject_path(id), b.at(subject_path(id))).reset();
  check(H5Ldelete(b.file.get(), subject_path(id).c_str(), H5P_DEFAULT), b.at(subject_path(id)), "remove");
  b.flush_durable(subject_path(id));
}

}  // namespace skinbank::store

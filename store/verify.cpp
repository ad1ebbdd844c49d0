// Whole-bank verification; what is checked and why: store/verify.h. Layout: docs/bank-format.md.
#include "store/verify.h"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <set>

#include "core/json_text.h"
#include "store/bank.h"
#include "store/detail/attributes.h"
#include "store/detail/bank_internal.h"
#include "store/detail/hdf5_handles.h"
#include "store/detail/verifier.h"

namespace skinbank::store {
namespace detail {

void Verifier::run() {
  silence_hdf5_errors();
  std::error_code ec;
  file_bytes_ = std::size_t(std::filesystem::file_size(path_, ec));
  if (ec) file_bytes_ = 0;
  // 1. Identity and layout version (Bank::open refuses other files and newer layouts).
  std::uint64_t template_faces = 0;
  std::vector<std::string> ids;
  try {
    bank_ = std::make_unique<Bank>(Bank::open(path_, OpenMode::ReadOnly));
    try {
      const TemplateRecord t = bank_->read_template();
      template_faces = t.mesh.faces.size();
      for (const char* d : {"vertices", "faces", "landmark_names", "landmark_vertices"})
        read_.insert(std::string("/template/") + d);
      report_.datasets += 4;
      report_.bytes += t.mesh.vertices.size() * sizeof(Vec3f) + t.mesh.faces.size() * sizeof(Tri) +
                       t.landmark_vertices.size() * 4;
      if (!t.mouth_closure.empty()) {
        read_.insert("/template/mouth_closure");
        ++report_.datasets;
        report_.bytes += t.mouth_closure.size() * 4;
      }
    } catch (const Error& e) {
      bank_problem("/template", message_of(e));
    }
    try {
      ids = bank_->list();
    } catch (const Error& e) {
      bank_problem("/subjects", message_of(e));
    }
  } catch (const Error& e) {
    bank_problem("/", message_of(e));
    return;
  }
  report_.subjects = ids.size();

  PlistHandle fapl(H5Pcreate(H5P_FILE_ACCESS), at("/"), "prepare to open");
  check(H5Pset_file_locking(fapl.get(), false, true), at("/"), "prepare to open");
  try {
    // Through the real file, so that its links resolve from its own folder (not a symbolic link's).
    file_ = FileHandle(H5Fopen(detail::real_path(name_).c_str(), H5F_ACC_RDONLY, fapl.get()), at("/"),
                       "open bank");
    links_ = detail::link_access(file_.get(), at("/"));
    dapl_ = PlistHandle(H5Pcreate(H5P_DATASET_ACCESS), at("/"), "prepare to open");
    detail::follow_links_read_only(dapl_.get(), file_.get(), at("/"));
  } catch (const StoreError& e) {
    bank_problem("/", message_of(e));
    return;
  }

  // 2. The known datasets of every subject, with their checks.
  for (const std::string& id : ids) {
    if (options_.on_subject) options_.on_subject(id);
    const std::size_t before = report_.problems.size();
    verify_subject(id, template_faces);
    // A problem of a subject linked from another bank file (a shard) names that file.
    std::optional<SubjectLink> link;
    try {
      link = bank_->link_of(id);
    } catch (const Error&) {
    }
    if (link)
      for (std::size_t k = before; k < report_.problems.size(); ++k)
        if (report_.problems[k].message.find(link->resolved.string()) == std::string::npos)
          report_.problems[k].message += " (in the linked bank " + link->resolved.string() + ")";
  }

  // 3. Everything else in the file (new datasets, the template if it failed above).
  walk(file_.get(), "", 0);
}

void Verifier::walk(hid_t group, const std::string& path, int depth) {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
    if (info->type == H5L_TYPE_HARD) static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  const std::string here = path.empty() ? "/" : path;
  if (H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names) < 0) {
    try {
      fail(at(here), "list the links of");
    } catch (const StoreError& e) {
      bank_problem(here, message_of(e));
    }
    return;
  }
  for (const std::string& name : names) {
    const std::string child = path + "/" + name;
    if (depth == 0 && name.starts_with("staging.damaged.")) {
      report_.notes.push_back("/" + name +
                              " is a staging area a writer set aside after a crash tore it "
                              "(not bank content; compact leaves it behind)");
      continue;
    }
    if (depth == 0 && name == "staging") {
      try {
        GroupHandle staging(H5Gopen2(group, "staging", H5P_DEFAULT), at("/staging"), "open group");
        H5G_info_t info{};
        check(H5Gget_info(staging.get(), &info), at("/staging"), "inspect");
        if (info.nlinks > 0)
          report_.notes.push_back("/staging holds " + std::to_string(info.nlinks) +
                                  " leftover(s) of a failed or killed writer (not bank content; the "
                                  "next writer removes them)");
      } catch (const StoreError& e) {
        report_.notes.push_back("/staging is unreadable (not bank content; the next writer replaces it): " +
                                message_of(e));
      }
      continue;
    }
    if (++walked_ > kMaxObjects) {
      bank_problem(here, "holds more than " + std::to_string(kMaxObjects) + " objects; walk stopped");
      return;
    }
    hid_t object = H5Oopen(group, name.c_str(), H5P_DEFAULT);
    if (object < 0) {
      try {
        fail(at(child), "open");
      } catch (const StoreError& e) {
        bank_problem(child, message_of(e));
      }
      continue;
    }
    H5O_info_t info{};
    const bool info_ok = H5Oget_info2(object, &info, H5O_INFO_BASIC) >= 0;
    const H5I_type_t kind = H5Iget_type(object);
    if (!info_ok || !seen_.insert({info.fileno, info.addr}).second) {
      H5Oclose(object);
      H5Eclear2(H5E_DEFAULT);
      continue;  // a second link to an object already walked
    }
    if (kind == H5I_GROUP) {
      if (depth + 1 >= kMaxDepth)
        bank_problem(child, "groups nest deeper than " + std::to_string(kMaxDepth) + " levels");
      else
        walk(object, child, depth + 1);
      H5Oclose(object);
    } else {
      H5Oclose(object);
      if (kind == H5I_DATASET && !read_.count(child)) verify_generic(child);
    }
  }
}

}  // namespace detail

VerifyReport verify_bank(const std::filesystem::path& path, const VerifyOptions& options) {
  VerifyReport report;
  detail::Verifier(path, options, report).run();
  return report;
}

std::string format_problem(const VerifyProblem& problem) {
  std::string line;
  if (!problem.subject.empty()) line = "subject '" + problem.subject + "': ";
  return line + problem.dataset + ": " + problem.message;
}

}  // namespace skinbank::store

// The checks of one subject: its attributes and its known datasets, for the verification
// (store/verify.h).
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

namespace skinbank::store::detail {

void Verifier::verify_subject(const std::string& id, std::uint64_t template_faces) {
  SubjectFacts f;
  f.id = id;
  f.group = "/subjects/" + id;
  f.template_faces = template_faces;
  try {
    // A subject merged by link is checked in the bank it links into; a missing one is one problem.
    if (const std::optional<SubjectLink> link = bank_->link_of(id)) {
      if (const std::string problem = bank_->link_problem(id); !problem.empty()) {
        report_.problems.push_back({id, f.group, "a link into " + link->resolved.string() + ", " + problem});
        return;
      }
    }
  } catch (const Error& e) {
    report_.problems.push_back({id, f.group, message_of(e)});
    return;
  }
  try {
    // The attributes themselves, never their summary (checked against them below).
    GroupHandle group(H5Gopen2(file_.get(), f.group.c_str(), links_.get()), at(f.group), "open");
    f.info = read_info_attributes(group.get(), at(f.group));
    f.info_ok = true;
    if (f.info.id != id)
      report_.problems.push_back({id, f.group, "attribute id is '" + f.info.id + "', not the group's name"});
    if (f.info.covered_count < f.info.mapped_count)
      report_.problems.push_back({id, f.group, "covered_count is below mapped_count"});
    verify_attribute_values(f);
  } catch (const Error& e) {
    report_.problems.push_back({id, f.group, "attributes: " + message_of(e)});
  }
  verify_attribute_checksum(f);
  // The optional groups' attributes, as SubjectReader reads them.
  f.two_stage = has_group(f, "two_stage");
  if (f.two_stage) {
    if (const auto levels = uint32_attribute(f, "two_stage", "levels")) {
      if (*levels > 3)
        report_.problems.push_back({id, f.group + "/two_stage",
                                    "attribute levels " + std::to_string(*levels) + " is outside [0, 3]"});
      else
        f.two_stage_levels = *levels, f.two_stage_levels_ok = true;
    }
    if (has_group(f, "two_stage/correction")) uint32_attribute(f, "two_stage/correction", "neighbours");
  }
  if (has_group(f, "correction")) uint32_attribute(f, "correction", "neighbours");
  for (const SubjectDataset& spec : subject_datasets()) verify_known(f, spec);
  verify_colour(f);
}

void Verifier::verify_colour(SubjectFacts& f) {
  const char* name = "attributes/colour";
  if (!has_group(f, name)) return;
  const std::string object = f.group + "/" + name;
  Element element = Element::U8;
  int cols = 0;
  try {
    DatasetHandle ds(H5Dopen2(file_.get(), object.c_str(), H5P_DEFAULT), at(object), "open dataset");
    TypeHandle type(H5Dget_type(ds.get()), at(object), "inspect dataset");
    DataspaceHandle space(H5Dget_space(ds.get()), at(object), "inspect dataset");
    const H5T_class_t klass = H5Tget_class(type.get());
    const std::size_t size = H5Tget_size(type.get());
    hsize_t dims[2] = {0, 0};
    if (klass == H5T_FLOAT && size == 4)
      element = Element::F32;
    else if (!(klass == H5T_INTEGER && size == 1 && H5Tget_sign(type.get()) == H5T_SGN_NONE))
      cols = -1;
    if (cols == 0 && H5Sget_simple_extent_ndims(space.get()) == 2 &&
        H5Sget_simple_extent_dims(space.get(), dims, nullptr) >= 0 && (dims[1] == 3 || dims[1] == 4))
      cols = int(dims[1]);
  } catch (const Error& e) {
    report_.problems.push_back({f.id, object, message_of(e)});
    return;
  }
  if (cols <= 0) {
    // Left to the walk over every dataset, which still reads its chunks.
    report_.problems.push_back({f.id, object, "is not (rows, 3 or 4) uint8 or float32"});
    return;
  }
  verify_known(f, colour_dataset(name, element, cols));
}

void Verifier::verify_attribute_values(SubjectFacts& f) {
  const SubjectInfo& i = f.info;
  const auto problem = [&](const std::string& message) {
    report_.problems.push_back({f.id, f.group, message});
  };
  if (!std::isfinite(i.to_scan.scale) || !(i.to_scan.scale > 0))
    problem("attribute to_scan_scale is " + std::to_string(i.to_scan.scale) +
            ", not a finite positive number");
  const auto& r = i.to_scan.rotation;
  bool rotation_ok = std::all_of(r.begin(), r.end(), [](double x) { return std::isfinite(x); });
  for (int a = 0; a < 3 && rotation_ok; ++a)
    for (int b = 0; b < 3; ++b) {
      const double dot = r[3 * a] * r[3 * b] + r[3 * a + 1] * r[3 * b + 1] + r[3 * a + 2] * r[3 * b + 2];
      if (std::abs(dot - (a == b ? 1.0 : 0.0)) > 1e-5) rotation_ok = false;
    }
  if (!rotation_ok) problem("attribute to_scan_rotation is not an orthonormal 3x3 matrix");
  if (!std::all_of(i.to_scan.translation.begin(), i.to_scan.translation.end(),
                   [](double x) { return std::isfinite(x); }))
    problem("attribute to_scan_translation is not finite");
  for (const auto& [name, value] : {std::pair{"fit_rms", i.fit_rms}, std::pair{"fit_max", i.fit_max}})
    if (!std::isfinite(value) || value < 0)
      problem(std::string("attribute ") + name + " is " + std::to_string(value) +
              ", not a finite non-negative number");
  try {
    const nlohmann::json params = parse_json(i.parameters_json, "attribute 'parameters'");
    if (!params.is_object()) {
      problem("attribute parameters is not a JSON object");
    } else if (const auto it = params.find("max_offset"); it != params.end()) {
      if (!it->is_number() || !std::isfinite(it->get<double>()) || !(it->get<double>() > 0))
        problem("parameter max_offset is not a finite positive number");
      else
        f.max_offset = it->get<double>();
    }
  } catch (const FormatError& e) {
    problem(message_of(e));
  }
}

void Verifier::verify_attribute_checksum(const SubjectFacts& f) {
  try {
    GroupHandle group(H5Gopen2(file_.get(), f.group.c_str(), links_.get()), at(f.group), "open");
    // The summary that list and info read must say what the attributes say.
    if (has_attribute(group.get(), kSummaryAttribute, at(f.group))) {
      const std::optional<SubjectInfo> summary =
          parse_summary(read_string_attribute(group.get(), kSummaryAttribute, at(f.group)));
      const std::string differs =
          summary ? info_difference(*summary, read_info_attributes(group.get(), at(f.group))) : "";
      if (!summary)
        report_.problems.push_back(
            {f.id, f.group,
             std::string("attribute ") + kSummaryAttribute + " is not a summary of the subject"});
      else if (!differs.empty())
        report_.problems.push_back({f.id, f.group,
                                    std::string("attribute ") + kSummaryAttribute +
                                        " disagrees with attribute " + differs +
                                        " (an attribute was changed after commit)"});
    }
    if (check_tri(H5Aexists(group.get(), kAttributesChecksum), at(f.group), "read attribute of") == 0) {
      report_.notes.push_back(
          "subject '" + f.id + "' has no attribute " + kAttributesChecksum +
          " (written before banks had it): its attributes are checked by their ranges only");
      return;
    }
    const std::string stored = read_string_attribute(group.get(), kAttributesChecksum, at(f.group));
    const std::string computed = attributes_checksum(group.get(), at(f.group));
    if (stored != computed)
      report_.problems.push_back({f.id, f.group,
                                  std::string("the attributes do not match their checksum ") +
                                      kAttributesChecksum + " (an attribute was changed after commit)"});
  } catch (const Error& e) {
    report_.problems.push_back({f.id, f.group, "attribute checksum: " + message_of(e)});
  }
}

bool Verifier::has_group(const SubjectFacts& f, const std::string& name) {
  // Link by link: H5Lexists fails (rather than answering no) when an intermediate link is missing.
  std::string path = f.group;
  bool present = H5Lexists(file_.get(), path.c_str(), links_.get()) > 0;
  for (std::size_t start = 0; present && start < name.size();) {
    const std::size_t end = std::min(name.find('/', start), name.size());
    path += "/" + name.substr(start, end - start);
    present = H5Lexists(file_.get(), path.c_str(), links_.get()) > 0;
    start = end + 1;
  }
  H5Eclear2(H5E_DEFAULT);
  return present;
}

std::optional<std::uint32_t> Verifier::uint32_attribute(const SubjectFacts& f, const char* group,
                                                        const char* name) {
  const std::string object = f.group + "/" + group;
  const Where where = at(object);
  const std::string what = std::string("read attribute '") + name + "' of";
  try {
    if (check_tri(H5Aexists_by_name(file_.get(), object.c_str(), name, links_.get()), where, what.c_str()) ==
        0) {
      report_.problems.push_back({f.id, object, std::string("attribute ") + name + " is missing"});
      return std::nullopt;
    }
    AttributeHandle attr(H5Aopen_by_name(file_.get(), object.c_str(), name, H5P_DEFAULT, links_.get()), where,
                         what.c_str());
    TypeHandle type(H5Aget_type(attr.get()), where, what.c_str());
    DataspaceHandle space(H5Aget_space(attr.get()), where, what.c_str());
    if (H5Tget_class(type.get()) != H5T_INTEGER || H5Sget_simple_extent_npoints(space.get()) != 1) {
      report_.problems.push_back(
          {f.id, object, std::string("attribute ") + name + " is not a single integer"});
      return std::nullopt;
    }
    std::uint32_t value = 0;
    check(H5Aread(attr.get(), H5T_NATIVE_UINT32, &value), where, what.c_str());
    return value;
  } catch (const StoreError& e) {
    report_.problems.push_back({f.id, object, message_of(e)});
    return std::nullopt;
  }
}

void Verifier::verify_known(SubjectFacts& f, const SubjectDataset& spec) {
  if (spec.optional_group && !has_group(f, spec.optional_group)) return;
  const std::string object = f.group + "/" + spec.name;
  read_.insert(object);
  DatasetProblems problems(report_, f.id, object, options_.problems_per_dataset);
  const Where where = at(object);
  std::uint64_t rows = 0;
  bool complete = false;
  try {
    if (H5Lexists(file_.get(), f.group.c_str(), links_.get()) <= 0 ||
        H5Lexists(file_.get(), object.c_str(), links_.get()) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      problems.add("is missing");
      spec.finish(f, 0, false, problems);
      return;
    }
    DatasetHandle ds(H5Dopen2(file_.get(), object.c_str(), dapl_.get()), where, "open dataset");
    ++report_.datasets;
    TypeHandle type(H5Dget_type(ds.get()), where, "inspect dataset");
    const H5T_class_t klass = H5Tget_class(type.get());
    const bool type_ok = spec.element == Element::F32
                             ? klass == H5T_FLOAT && H5Tget_size(type.get()) == 4
                             : klass == H5T_INTEGER &&
                                   H5Tget_size(type.get()) == element_size(spec.element) &&
                                   H5Tget_sign(type.get()) == H5T_SGN_NONE;
    const std::uint64_t row_bytes = element_size(spec.element) * std::uint64_t(spec.cols);
    std::vector<hsize_t> dims;
    if (!type_ok) {
      problems.add(std::string("is not ") + element_name(spec.element));
    } else if (extent(ds.get(), object, dims, row_bytes, problems)) {
      const std::size_t expected_rank = spec.cols == 1 ? 1 : 2;
      rows = dims[0];
      if (dims.size() != expected_rank || (spec.cols > 1 && dims[1] != hsize_t(spec.cols))) {
        problems.add("has shape other than (rows, " + std::to_string(spec.cols) + ")");
      } else {
        const std::int64_t expected = spec.expected_rows(f);
        bool rows_ok = true;
        if (expected >= 0 && rows != std::uint64_t(expected)) {
          problems.add("has " + std::to_string(rows) + " rows, expected " + std::to_string(expected) + " (" +
                       spec.rows_rule + ")");
          rows_ok = false;
        }
        std::vector<std::uint8_t> buffer(std::size_t(std::min<std::uint64_t>(rows, kBlockRows) * row_bytes));
        const std::size_t before = problems.count();
        check_chunk_index(ds.get(), true, file_bytes_of(ds.get()), where, problems);
        bool all_read = problems.count() == before;
        // A damaged chunk index is not trusted with reads.
        for (std::uint64_t first = 0; all_read && first < rows; first += kBlockRows) {
          const std::size_t n = std::size_t(std::min<std::uint64_t>(kBlockRows, rows - first));
          try {
            DataspaceHandle file_space(H5Dget_space(ds.get()), where, "read");
            const hsize_t start[2] = {first, 0}, count[2] = {n, hsize_t(spec.cols)};
            check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
                  where, "read");
            DataspaceHandle memory_space(H5Screate_simple(int(expected_rank), count, nullptr), where, "read");
            check(H5Dread(ds.get(), memory_type(spec.element), memory_space.get(), file_space.get(),
                          H5P_DEFAULT, buffer.data()),
                  where, "read");
          } catch (const StoreError& e) {
            problems.add("rows " + std::to_string(first) + ".." + std::to_string(first + n - 1) + ": " +
                         message_of(e));
            all_read = false;
            continue;
          }
          report_.bytes += n * row_bytes;
          spec.check(f, Block{first, n, spec.cols, buffer.data()}, problems);
        }
        complete = all_read && rows_ok;
      }
    }
  } catch (const StoreError& e) {
    problems.add(message_of(e));
  }
  spec.finish(f, rows, complete, problems);
}

}  // namespace skinbank::store::detail

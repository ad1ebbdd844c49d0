#pragma once
// Whole-bank verification (`skinbank verify`): everything a damaged bank could get wrong, found by
// reading every byte of stored data once.
//
// 1. The file opens as a skinbank bank of a layout version this code reads (Bank::open).
// 2. The template reads and is consistent (faces and landmarks index its vertices).
// 3. Per subject, the known datasets (docs/bank-format.md) are read whole, chunk by chunk, with
//    their checks: rows against the subject's attributes, value ranges (skin/triangle < domain
//    triangles, finite u, v, d of mapped rows, face and unmapped indices < vertex_count, flags that
//    agree with skin/triangle), and counts (mapped rows == mapped_count). The optional groups
//    correction/ and two_stage/ (docs/bank-format.md), when present, get the checks
//    SubjectReader::read_correction and read_two_stage make, row by row: finite positions and u, v, d,
//    center tuples mapped and on their domain, two-stage tuples on the base model's domain (and then
//    skin/triangle on the simplified model's), cluster ids below the cluster count or the outside
//    marker and agreeing with unmapped_covered, cluster_start running from 0, non-decreasing, to the
//    length of cluster_centers, center rows below the center count, and the row counts of each group
//    against each other and the subject's unmapped vertices. Together these are the conditions under
//    which reconstituting the subject on its own base yields exactly its recorded vertex_count
//    vertices, all finite.
// 4. Every other dataset found by walking the file (except /staging, which is not bank content) is
//    read chunk by chunk too, so HDF5's Fletcher32 checks every stored chunk of the file.
//
// Adding a dataset to the layout: add one entry to the table in verify.cpp (kSubjectDatasets) with
// its optional group (if any), element type, expected row count and a block check; without an entry
// it is still read and checksummed by step 4.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace skinbank::store {

struct VerifyProblem {
  std::string subject;  //!< subject id, empty for the bank as a whole or the template
  std::string dataset;  //!< HDF5 path of the object hit ("/subjects/igea/skin/uvd"), or "/"
  std::string message;  //!< what is wrong, a complete sentence fragment
};

struct VerifyReport {
  std::vector<VerifyProblem> problems;
  std::vector<std::string> notes;  //!< harmless findings (e.g. writer leftovers in /staging)
  std::uint64_t subjects = 0;      //!< subjects listed
  std::uint64_t datasets = 0;      //!< datasets read
  std::uint64_t bytes = 0;         //!< bytes of data read (uncompressed)
  bool ok() const { return problems.empty(); }
};

struct VerifyOptions {
  //! Problems reported per dataset before the rest are only counted (one damaged chunk would
  //! otherwise repeat for every row of it).
  std::size_t problems_per_dataset = 5;
  //! Called with each subject's id before its data is read (a progress display); may be empty.
  std::function<void(const std::string& subject)> on_subject;
};

//! Reads and checks the whole bank at path. Damage is reported in the result, never thrown;
//! nothing is written (the bank is opened read-only, without the writer lock).
VerifyReport verify_bank(const std::filesystem::path& path, const VerifyOptions& options = {});

//! One line per problem: "subject '<id>': <dataset>: <message>" (or "<dataset>: <message>").
std::string format_problem(const VerifyProblem& problem);

}  // namespace skinbank::store

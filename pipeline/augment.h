#pragma once
// The `augment` operation: resolution augmentation of a low-quality scan (paper 002). The template is
// fitted to the scan (its base model; holes keep the RBF position, outliers are rejected by the
// refinement's distance threshold and normal agreement), optionally exaggerated, and one or more bank
// skins are reconstituted on it. The scan's own fit is not stored in the bank.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/exaggeration.h"
#include "pipeline/fit.h"
#include "pipeline/progress.h"
#include "pipeline/reconstitute.h"
#include "store/bank.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {

struct AugmentOptions {
  std::filesystem::path bank;
  bool keep = false;                  //!< also write the scan's base model and landmarks next to each output
  FitJobOptions fit;                  //!< fit.scan and fit.landmarks come from each job
  ExaggerationOptions exaggeration;   //!< factor: each job's own
  Outside outside = Outside::Follow;  //!< the skins' parts outside the template
  std::size_t chunk = 1 << 16;        //!< vertices per pipeline chunk
};

//! One scan to augment.
struct AugmentJob {
  std::filesystem::path input;
  std::optional<std::filesystem::path> landmarks;
  std::vector<std::string> skins;
  double exaggeration = 0;
  std::string output;  //!< may hold {skin}, replaced by each skin's id (needed for several skins)
  std::optional<std::filesystem::path> output_dir;  //!< manifest jobs: every output must stay inside it
};

struct AugmentResult {
  std::uint64_t scan_triangles = 0, triangles = 0;   //!< of the input; written over all outputs
  double fit_rms = 0;                                //!< relative to the scan diagonal
  std::size_t refined = 0, kept = 0;                 //!< base vertices refined; kept at the RBF position
  std::vector<std::filesystem::path> outputs;        //!< one per skin
  std::vector<std::vector<std::string>> provenance;  //!< per output: what made it (its header comments)
  std::string exaggeration_note;                     //!< set when the exaggerated base self-intersects
  std::string fit_line;  //!< how the landmarks were found and the fit judged (describe_fit)
  double seconds = 0;
};

//! A manifest row: a job, or the reason the row is malformed.
struct ManifestRow {
  std::size_t line = 0;
  std::optional<AugmentJob> job;  //!< empty when the row itself is malformed
  std::string error;
};

//! Reads a manifest, CSV with a header naming some of input, landmarks, skins, exaggeration, output
//! (paths relative to the manifest, outputs relative to `output_dir` and never outside it). `defaults` gives
//! the skins and the factor of rows that leave them empty. \throw FormatError on a bad header or an
//! unreadable file.
std::vector<ManifestRow> read_manifest(const std::filesystem::path& path,
                                       const std::filesystem::path& output_dir, const AugmentJob& defaults);

//! One row of a manifest run by augment_manifest: its job and result, or why it failed.
struct AugmentRowResult {
  std::size_t line = 0;
  std::optional<AugmentJob> job;  //!< empty when the row itself is malformed
  AugmentResult result;           //!< when error is empty
  std::string error;
};

struct AugmentManifestResult {
  std::vector<AugmentRowResult> rows;  //!< in manifest order
  std::size_t failed = 0;
};

//! The bank opened once for any number of jobs (bounded memory: one scan, one base, one streamed output
//! at a time).
class Augmenter {
 public:
  //! \throw StoreError when the bank cannot be opened.
  explicit Augmenter(const AugmentOptions& options);
  //! Records a file no job may write (a manifest, the scans of all its rows): every job's outputs are
  //! checked against these, the bank, the regions file, and its own scan and landmarks before it starts.
  void add_input(const std::filesystem::path& input, const std::string& what);
  const AugmentOptions& options() const { return o_; }
  //! \throw InvalidInput / FormatError / StoreError on bad input (an output naming an input, one
  //! outside the manifest's output folder), before the fit when a skin is unknown.
  AugmentResult run(const AugmentJob& job, Progress& progress = quiet_progress()) const;

 private:
  //! The options, the job, and every file it writes against every input. \throw InvalidInput.
  void check_job(const AugmentJob& job) const;
  //! The skins' base-model levels (one for all). \throw for an unknown skin.
  std::uint32_t skin_levels(const AugmentJob& job) const;
  //! The scan's base model (and, with `keep`, its landmarks and base written beside the output).
  FramedBase fit_job(const AugmentJob& job, const SubdivisionHierarchy& hierarchy, Progress& progress,
                     AugmentResult& r) const;
  void reconstitute_skins(const AugmentJob& job, const FramedBase& shape, const ExaggerationOptions& ex,
                          Progress& progress, AugmentResult& r) const;

  AugmentOptions o_;
  stream::InputFiles inputs_;
  store::Bank bank_;
  store::TemplateRecord tmpl_;
};

//! The jobs of a manifest (read_manifest) one after the other into the folder `output_dir` (created):
//! every row's files are inputs no job may write; a row that fails is told to progress.failed
//! ("<manifest> line N: <problem>") and the others go on. \throw as read_manifest, InvalidInput when the
//! folder names an input.
AugmentManifestResult augment_manifest(Augmenter& augmenter, const std::filesystem::path& manifest,
                                       const std::filesystem::path& output_dir, const AugmentJob& defaults,
                                       Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline

#pragma once
// The one description of each operation's options (pipeline/option_table.h): the command line, the
// Python module, the manifests and the stored parameters are all made from these tables, and each
// operation validates its options with them at its entry. docs/options.md lists them.
#include <string>

#include "pipeline/add.h"
#include "pipeline/augment.h"
#include "pipeline/build.h"
#include "pipeline/center.h"
#include "pipeline/export.h"
#include "pipeline/fit.h"
#include "pipeline/option_table.h"
#include "pipeline/reconstitute.h"
#include "pipeline/render.h"

namespace skinbank::pipeline {

//! Fitting the template to a scan: `fit`, and the fit of `add` and `augment`.
const OptionTable<FitJobOptions>& fit_options();
//! `add` (its fit's options included); the build manifest's columns are the ones marked kManifest.
const OptionTable<AddOptions>& add_options();
//! Exaggeration against the center face: `reconstitute` and `augment`.
const OptionTable<ExaggerationOptions>& exaggeration_options();
//! `reconstitute` (its exaggeration's options included).
const OptionTable<ReconstituteOptions>& reconstitute_options();
//! `augment`'s options shared by all of its jobs (the fit's and the exaggeration's included).
const OptionTable<AugmentOptions>& augment_options();
//! One augment job: the scan and what is made of it; the augment manifest's columns.
const OptionTable<AugmentJob>& augment_job_options();

//! `build`'s own options (its rows' defaults are add's options marked kManifest).
const OptionTable<BuildOptions>& build_options();
//! `center`.
const OptionTable<CenterOptions>& center_options();
//! `regions`: how the template's face regions are grown.
const OptionTable<RegionGrowthOptions>& regions_options();
//! `export --bases`.
const OptionTable<ExportBasesOptions>& export_bases_options();
//! `export --displacement-map`.
const OptionTable<DisplacementMapOptions>& displacement_map_options();

//! `render`: pictures of mesh files or of a bank's subjects.
const OptionTable<RenderPictureOptions>& render_options();

//! Every table above as Markdown, one section per operation (docs/options.md is this text).
std::string options_reference();

}  // namespace skinbank::pipeline

#pragma once
// Print preparation: a scan (or any surface, or a face reconstituted from a bank) made into a closed
// mesh for 3D printing: scaled to a height in millimetres, voxelised into a shell or a solid relief
// with a flat back (compute/print/printable_mesh.h), checked (compute/print/print_check.h) and
// written. The input is streamed: its vertices are held (scaled into millimetres in place), its
// triangles are read from the file chunk by chunk in each pass the geometry makes. A bank input is
// first reconstituted, streaming, to a temporary PLY beside the output, removed at the end.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "compute/print/mesh_shells.h"
#include "compute/print/print_check.h"
#include "compute/print/print_decimation.h"
#include "compute/print/printable_mesh.h"
#include "pipeline/exaggeration.h"
#include "pipeline/option_table.h"
#include "pipeline/progress.h"

namespace skinbank::pipeline {

struct PrintJobOptions {
  std::filesystem::path input;      //!< surface mesh (.ply, .obj, .stl) or a bank (.h5, .hdf5) with `skin`
  std::filesystem::path output;     //!< .stl (binary), .ply, .obj or .3mf (millimetres, colours)
  std::optional<double> height_mm;  //!< height of the printed part along +y, shell included; or
  double scale = 0;                 //!< millimetres per mesh unit (exactly one of the two)
  print::PrintOptions print;
  //! Decimation of the result (compute/print/print_decimation.h): the tolerance in mm; unset = a
  //! quarter of the voxel (below what the meshing itself places a vertex to), 0 = no decimation.
  std::optional<double> decimate_mm;
  bool check = true;  //!< run the printability check of the result
  // A bank input: the skin printed, on the shape's base model, exaggerated against the center face.
  std::string skin, shape;
  ExaggerationOptions exaggeration;
};

struct PrintJobResult {
  print::PrintResult result;
  std::optional<print::Decimation> decimation;  //!< when decimated
  //! With `height`: the part's height as meshed (and decimated), and the uniform factor that then
  //! made it exactly `height` tall (1 without `height`).
  double meshed_height_mm = 0, height_factor = 1;
  bool coloured = false;                   //!< a 3MF output given the input's vertex colours
  double seconds = 0;                      //!< from the start to the written file
  std::optional<print::PrintCheck> check;  //!< when checked
  //! With the check: its shells split by orientation into separate parts (outward, positive volume)
  //! and the walls of enclosed cavities (inward, negative); the shell of a closed scan is hollow, one
  //! part around one cavity.
  std::uint64_t parts = 0, cavities = 0;
  std::vector<print::Shell> shells;  //!< when there are several: by decreasing |volume|
};

//! The one description of print's options (pipeline/option_table.h); lengths are written with a unit
//! (60mm, 6cm; a bare number is mm). Here beside PrintJob, which alone links the print geometry.
const OptionTable<PrintJobOptions>& print_options();

//! One print: constructing it checks the options, reconstitutes a bank input, reads the surface's
//! vertices and estimates the memory (what the command reports before the long work); run() makes,
//! writes and checks the printable mesh.
class PrintJob {
 public:
  //! \throw InvalidInput / FormatError on bad options or input.
  PrintJob(const PrintJobOptions& o, Progress& progress = quiet_progress());
  ~PrintJob();
  PrintJob(const PrintJob&) = delete;
  PrintJob& operator=(const PrintJob&) = delete;

  std::uint64_t vertices() const;            //!< held
  std::uint64_t face_records() const;        //!< streamed
  double factor() const { return factor_; }  //!< mm per input unit
  const print::MemoryEstimate& estimate() const { return estimate_; }

  //! Writes the result; outcome.check says whether it passed the printability check.
  //! \throw InvalidInput when the estimate exceeds the memory limit.
  PrintJobResult run(Progress& progress = quiet_progress());

 private:
  struct Input;
  PrintJobOptions o_;
  std::unique_ptr<Input> input_;
  double factor_ = 0;
  print::MemoryEstimate estimate_;
  //! The decimation tolerance for the voxel size used (0: none).
  double decimation_tolerance(double voxel_mm) const;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace skinbank::pipeline

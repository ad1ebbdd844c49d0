#pragma once
// Reconstitution of a scan from its 3D skin on a base model (method.md steps 6-8; paper 001 section 5,
// paper 000 section 6 (exaggeration, after Brennan 1985), paper 002 section 2.3).
//
// Frames: each base model is stored in its scan's frame together with the similarity `to_scan` from
// the template's normalized frame (paper 000 section 3.2). The center face and exaggeration live in the
// normalized frame; results go back to the frame of the subject whose shape is used. Skin offsets d are
// in the skin's scan units and are rescaled by scale(shape) / scale(skin).
#include <cstdint>
#include <span>
#include <vector>

#include "compute/point_to_surface.h"
#include "compute/similarity.h"
#include "core/types.h"

namespace skinbank {

//! A base model with its frame.
struct FramedBase {
  std::vector<Vec3f> base;      //!< scan frame
  SimilarityTransform to_scan;  //!< normalized -> scan
};

//! to_scan^-1 (base), in double precision.
std::vector<Vec3d> normalized_base(const FramedBase& b);

//! Vertex-wise mean of normalized bases (paper 000 section 6: the center face).
//! \throw InvalidInput when the list is empty or the bases differ in vertex count.
std::vector<Vec3d> center_face(std::span<const FramedBase> bases);

//! The center face summed one base model at a time, for banks whose bases are read one by one: the
//! same sums in the same order as center_face, so the same result bit for bit, holding one base.
class CenterFaceSum {
 public:
  //! \throw InvalidInput when b's vertex count differs from the first base's.
  void add(const FramedBase& b);
  std::size_t count() const { return count_; }
  //! \throw InvalidInput when nothing was added.
  std::vector<Vec3d> mean() const;

 private:
  std::vector<Vec3d> sum_;
  std::size_t count_ = 0;
};

//! Brennan's exaggeration M + ef (M - center) in the normalized frame, returned in the subject's scan
//! frame. ef == 0 returns the base unchanged (bit for bit).
//! \throw InvalidInput on a vertex count mismatch or non-finite ef.
std::vector<Vec3f> exaggerate(const FramedBase& subject, std::span<const Vec3d> center, double ef);

//! Steered exaggeration: M + ef w_i (M - center) with one weight per base vertex (region weights
//! carried to the base, compute/face_regions.h). Empty weights = all 1 (the same as above).
//! \throw InvalidInput on a vertex or weight count mismatch or a non-finite ef or weight.
std::vector<Vec3f> exaggerate(const FramedBase& subject, std::span<const Vec3d> center, double ef,
                              std::span<const double> weights);

//! Evaluates skin tuples on one domain; thread-safe.
class Reconstitutor {
 public:
  //! \param offset_scale multiplies every d (scale(shape) / scale(skin); 1 for a round trip).
  //! \param unmapped_map maps a stored original position (skin's scan frame) into the output frame.
  Reconstitutor(NormalMesh domain, double offset_scale, SimilarityTransform unmapped_map);
  //! out[i] = the reconstituted position of tuples[i]; for unmapped tuples out[i] is left as is.
  //! \throw InvalidInput if a tuple's triangle is out of range for the domain (a corrupt or foreign skin).
  void evaluate(std::span<const SkinTuple> tuples, std::span<Vec3f> out) const;
  Vec3f place_unmapped(const Vec3f& original) const { return Vec3f(unmapped_map_.apply(Vec3d(original))); }
  const NormalMesh& domain() const { return domain_; }

 private:
  NormalMesh domain_;
  double offset_scale_;
  SimilarityTransform unmapped_map_;  // exact identity when skin and shape are the same subject
};

}  // namespace skinbank

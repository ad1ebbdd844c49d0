#pragma once
// Detail correction of the scan vertices that could not be mapped (paper 000 section 7.3, paper 002
// section 2.3.1; method.md "Filling what could not be mapped"), and the smooth deformation that moves
// the scan parts outside the template's coverage with the base model.
//
// Capture side: NearestMapped finds, for each unmapped vertex, its k nearest mapped scan vertices
// (spatial neighbours) in one streaming pass over the mapped ones, holding only the unmapped vertices
// (a k-d tree) and k neighbours each.
//
// Reconstitution side: the neighbours are RBF centers. Their original positions (the scan) and their
// reconstituted positions (the new base model) give a displacement field; a network trained on one
// cluster's centers moves that cluster's unmapped vertices (paper 000 Fig. 23: the statically
// captured point is displaced so that it conforms to the surface around it). The scan parts outside
// the template (back of the head, ears, neck) are moved by one field trained on the base model's own
// change plus the mapped vertices along their border, so that the seam stays closed.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "compute/rbf_deformation.h"
#include "core/types.h"

namespace skinbank {

//! The k nearest offered points of each query point, within a radius. Memory: O(queries * k).
//! Queries sit in a k-d tree whose nodes know the largest current search radius below them, so an
//! offered point only visits the queries it can still improve.
class NearestMapped {
 public:
  //! \param queries the unmapped positions; \param k neighbours kept per query (>= 1);
  //! \param radius nothing farther than this is kept (> 0).
  //! \throw InvalidInput on k < 1, a non-positive radius or a non-finite query.
  NearestMapped(std::span<const Vec3f> queries, int k, float radius);
  //! Offers a mapped point with its scan vertex id. Not thread-safe; ids may come in any order.
  void offer(std::uint32_t id, const Vec3f& p);
  //! The ids of query i's neighbours, nearest first (fewer than k when fewer lie within the radius).
  std::vector<std::uint32_t> neighbours(std::size_t query) const;
  std::size_t size() const { return count_.size(); }

 private:
  struct Node {
    Box3f box;
    float max_r2 = 0;  // largest current squared search radius of the queries below
    std::uint32_t parent = 0, left = 0, right = 0, first = 0, last = 0;  // leaf: [first, last) of order_
  };
  std::uint32_t build(std::uint32_t parent, std::uint32_t first, std::uint32_t last);
  float radius2(std::uint32_t query) const;
  void refresh(std::uint32_t leaf);

  int k_;
  float r2_;
  std::vector<Vec3f> points_;           // queries, in order_ order
  std::vector<std::uint32_t> order_;    // tree position -> query index
  std::vector<std::uint32_t> leaf_of_;  // tree position -> leaf node
  std::vector<Node> nodes_;
  std::vector<float> heap_d2_;  // per tree position, k slots: a max-heap of squared distances
  std::vector<std::uint32_t> heap_id_;
  std::vector<std::uint8_t> count_;         // per tree position, slots used (k <= 255)
  std::vector<std::uint32_t> position_of_;  // query index -> tree position
};

//! Kernel of the correction networks.
enum class CorrectionKernel {
  Multiquadric,  //!< Hardy's multiquadric with a constant term: bounded off the centers (default)
  Thin_plate,    //!< r^2 log r with an affine term: reproduces affine changes exactly
};

struct CorrectionOptions {
  CorrectionKernel kernel = CorrectionKernel::Multiquadric;
  //! Largest number of centers of one network; a larger set is thinned evenly (the solve is O(n^3)).
  std::size_t max_centers = 1000;
  //! Centers of the outside field taken from the base model (the rest come from the seam).
  std::size_t max_base_centers = 600;
  //! From this many outside vertices on, the outside field is sampled on a lattice and interpolated
  //! (OutsideField); below, it is evaluated exactly at every vertex.
  std::size_t lattice_min_points = 20000;
};

//! Moves `points` by the displacement field that takes each center from `from[i]` to `to[i]`
//! (RBF networks, one per coordinate, on the displacement). Duplicate centers are merged (their
//! displacements averaged). With fewer than 4 distinct centers, or when the system is singular, the
//! mean displacement is applied instead and `fallback` is set.
//! \throw InvalidInput when from and to differ in size or hold non-finite values.
std::vector<Vec3f> displace(std::span<const Vec3f> from, std::span<const Vec3f> to,
                            std::span<const Vec3f> points, const CorrectionOptions& options,
                            bool* fallback = nullptr);

//! The unmapped vertices of one subject and the RBF centers around them, as stored in the bank
//! (docs/bank-format.md, group correction/). All positions are in the output frame.
struct CorrectionProblem {
  static constexpr std::uint32_t kOutside = 0xffffffffu;
  std::span<const Vec3f> unmapped;                 //!< original positions (K)
  std::span<const std::uint32_t> cluster;          //!< per unmapped vertex: hole cluster, or kOutside
  std::span<const std::uint64_t> cluster_start;    //!< CSR over cluster_centers (clusters + 1)
  std::span<const std::uint32_t> cluster_centers;  //!< rows of center_from / center_to
  std::span<const std::uint32_t> outside_centers;  //!< rows: the mapped neighbours of outside vertices
  std::span<const Vec3f> center_from;              //!< centers' original positions
  std::span<const Vec3f> center_to;                //!< centers' reconstituted positions
  std::span<const Vec3f> base_from, base_to;       //!< base model before / after (outside field)
};

struct CorrectionResult {
  std::vector<Vec3f> positions;  //!< per unmapped vertex; outside ones only when follow is set
  std::size_t clusters = 0;      //!< networks solved for holes
  std::size_t fallbacks = 0;     //!< of them, moved by their mean displacement only
  std::size_t outside = 0;       //!< outside vertices
};

//! The smooth field that moves the scan parts outside the template (used by correct_unmapped, and
//! by a streaming reconstitution, which moves the outside vertices chunk by chunk). It is trained on
//! the mapped vertices along the border of the outside parts (problem.outside_centers, which keep the
//! seam closed) and on the base model's change (base_from -> base_to, which carries the face's change
//! to the rest of the head). Only the centers and base models of `problem` are read; `unmapped` and
//! `cluster` may be empty.
//!
//! With `lattice` set, move() samples the field lazily at the corners of a cubic lattice (edge the
//! seam centers' mean spacing, at most 512 cells along the centers' box extended by its size on
//! every side) and interpolates trilinearly: the cost grows with the area the points cover instead of
//! their number times the centers (a 17M-triangle head has about 7M outside vertices and 1,000 centers).
//! Corners are computed once, by whichever thread needs them first, and are deterministic, so the
//! result does not depend on the thread count or the order of the calls. Points beyond the lattice are
//! evaluated exactly. A field with no change (a round trip) is zero everywhere, so the points stay
//! exactly where they are.
class OutsideField {
 public:
  //! \throw InvalidInput on inconsistent sizes, center rows out of range or non-finite centers.
  OutsideField(const CorrectionProblem& problem, const CorrectionOptions& options, bool lattice);
  ~OutsideField();
  OutsideField(const OutsideField&) = delete;
  OutsideField& operator=(const OutsideField&) = delete;

  //! The moved position of an original position (output frame). Thread-safe.
  Vec3f move(const Vec3f& p) const;
  //! Moves every point in place, in parallel.
  void move(std::span<Vec3f> points) const;
  std::size_t centers() const;
  //! Lattice corners computed so far (0 without a lattice).
  std::size_t corners_evaluated() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! Places every unmapped vertex: hole clusters by their own networks (in parallel), outside vertices
//! by the outside field when `follow` is set (else left at their original position).
//! \throw InvalidInput on inconsistent sizes or indices out of range.
CorrectionResult correct_unmapped(const CorrectionProblem& problem, bool follow,
                                  const CorrectionOptions& options);

}  // namespace skinbank

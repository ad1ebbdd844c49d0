#pragma once
// Template preparation: fairing the places where the template's surface folds back on itself.
//
// A template of a closed face can curl its surface under where the face closes: MediaPipe's canonical
// face has its inner lips rolled into the mouth (the upper lip's underside faces straight down onto the
// strip that closes the mouth) and a pocket at each mouth corner, where neighbouring faces turn by
// far more than a right angle. Fitted to a scan (compute/base_fitting.h), such a place goes wrong in every
// subject: the vertex normals of the two sides cross, so their refinement rays meet the same lip from both
// sheets, and the base's sheets there touch or pass through each other; the fold guard can only step
// the vertices back towards the curl, off the scan; and since each subject's base breaks a little
// differently, an exaggeration against the center face amplifies the difference and the base
// intersects itself at small factors.
//
// The fairing removes the curl from the template, once, before anything is fitted to it: every pair
// of neighbouring faces whose normals turn by `fold_angle` degrees or more marks the vertices of their
// shared edge, those vertices and `rings` rings of neighbours around them are freed, and the freed
// vertices are placed where each is the mean of its neighbours (a discrete membrane, the harmonic
// interpolation of the surrounding fixed vertices; uniform weights, solved exactly as one sparse
// symmetric positive definite system). If a fold remains, its vertices and their rings join the free
// set and the system is solved again (from the original positions), at most `max_rounds` times.
// Boundary vertices (the template's outline) never move, nor does anything away from a fold, so a
// template without folds is returned unchanged and fairing is idempotent. Feature points may move (the
// fit maps them onto the scan's landmarks wherever they lie on the template).
#include <cstddef>

#include "core/types.h"

namespace skinbank {

struct TemplateFairingOptions {
  //! A pair of neighbouring faces whose normals turn by at least this many degrees is a fold.
  double fold_angle = 90;
  //! Rings of neighbours freed around each fold edge's vertices (0 = only the edge's vertices).
  int rings = 1;
  //! Solves with a growing free set before giving up on the folds that remain.
  int max_rounds = 8;
};

struct TemplateFairing {
  std::size_t fold_edges = 0;       //!< fold edges of the input
  std::size_t moved = 0;            //!< vertices placed by the membrane
  std::size_t remaining_folds = 0;  //!< fold edges left after the last round (0 unless max_rounds ran out)
  double largest_turn_before = 0;   //!< degrees, over all interior edges
  double largest_turn_after = 0;
};

//! Fairs the folds of `mesh` in place (see the file comment) and says what it did. Faces are not
//! changed. \throw InvalidInput if a face indexes a missing vertex or repeats one, or a vertex is not
//! finite.
TemplateFairing fair_template_folds(Mesh& mesh, const TemplateFairingOptions& options = {});

}  // namespace skinbank

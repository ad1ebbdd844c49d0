#pragma once
// Facial landmarks of a 3D scan from pictures of it: the scan is rendered with our own ray caster,
// faces and their 68 iBUG points are found in the pictures by dlib (face_detector.h), and each point
// is carried back to the surface by a ray cast through its pixel.
//
// Orientation is searched, not assumed: the scan is seen from 26 directions around its bounding
// sphere (the cube's faces, edges and corners: every direction is within 28 degrees of one), each
// with the camera turned about its axis by multiples of 45 degrees (the lights turn with it), and the
// detector scores every picture; a face seen from behind (a mask's hollow) is not taken. The best is
// refined: the points found give the face's own frame (a similarity fit of the template's points onto
// them), the face is rendered again straight on and close up, and the points are read again, until
// the frame settles. The last close-up is framed by the template's face surface laid onto the scan's,
// a frame that depends on the surface and not on the pose the scan came in, so that the detector sees
// every pose of a scan alike. Hints (--up, --front) only narrow the search.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "compute/landmarks/face_detector.h"
#include "compute/similarity.h"
#include "core/types.h"

namespace skinbank::landmarks {

//! dlib's 68-point scheme: 0-16 jaw line (a silhouette: where it lies depends on the view), 17-26
//! brows, 27-35 nose, 36-47 eyes, 48-67 mouth. The 51 points from 17 on do not depend on the view.
constexpr int kPoints = 68;
constexpr int kFirstInner = 17;

struct ImageLandmarkOptions {
  std::optional<Vec3f> up;          //!< the scan's up axis, when known: only views that keep it up are tried
  std::optional<Vec3f> front;       //!< the direction the face looks to, when known: only views from its side
  std::uint32_t search_size = 320;  //!< pixels across the orientation-search pictures
  std::uint32_t detail_size = 480;  //!< pixels across the close-up pictures the points are read from
  //! Close-up framing: the picture's half-width as a multiple of the eye-to-mouth distance.
  float detail_radius = 2.2f;
  //! Close-up passes framed by the points at most (stops early once the frame settles; after 2 when
  //! a surface-framed close-up follows, which needs only a start).
  int refinements = 4;
  double min_score = 0;   //!< detections scoring below this are ignored (dlib's own threshold is 0)
  double sure_score = 1;  //!< the search stops after a stage whose best detection scores this much
  //! Move the points by the detector's bias on our pictures (detector_bias()); not on the template.
  bool correct_bias = true;
  //! Read the points a last time in the frame that lays the template's face surface onto the scan's
  //! (TemplateReference::surface_points), which depends on the surface alone and not on how the scan
  //! was posed, so that every pose of a scan is pictured alike.
  bool surface_frame = true;
  //! Readings of the last close-up averaged (FaceDetector::landmarks()).
  int final_readings = 16;
  //! With a reference, after the bias: read the mouth's corners again where the groove between the
  //! lips ends, where it plainly ends elsewhere than the detector read them (detail/lips_groove.h).
  bool reread_mouth_corners = true;
};

struct ImageLandmarks {
  bool found = false;
  double score = 0;                         //!< the detector's score on the last close-up picture
  double search_score = 0;                  //!< the best score of the orientation search
  Vec3f front, up;                          //!< the face's frame in the scan: where it looks, and its up
  std::array<Vec3f, kPoints> points{};      //!< on the scan surface
  std::array<std::uint8_t, kPoints> hit{};  //!< 1 when the point's ray met the surface
  int views = 0;                            //!< pictures given to the detector
  int refinements = 0;                      //!< close-up passes made
  //! The template's face surface, laid onto the scan's from the points' frame, settled (surface_frame):
  //! a face's does; on a surface that is no face (a face-like pattern on the back of a head) it may
  //! find no place to rest.
  bool surface_settled = false;
  //! ... and settled near that frame: the last close-up was framed by it.
  bool surface_framed = false;
  //! With surface_framed: how well the template's face surface lies on the scan's there, the median
  //! distance of its points to the surface (in eye-mouth distances) and the fraction of them that met it.
  double surface_distance = 0, surface_met = 0;
  //! The last close-up's face box, its top-left and bottom-right corners on the picture's plane
  //! through the face.
  std::array<Vec3f, 2> box{};
  //! How far the corners 48 and 54 were moved to where the lips' groove ends (reread_mouth_corners),
  //! in eye-mouth distances; 0 for a corner left where it was read.
  std::array<float, 2> corner_moved{};
  double search_seconds = 0, seconds = 0;  //!< wall time of the orientation search, and of everything
};

//! The template's side of the image landmarks: where the 68 points fall on its own pictures, and
//! how far each lies from the template's named feature point of the same anatomical meaning (the
//! detector's bias on rendered faces: on pictures without colour it sets the brows low, for one).
struct TemplateReference {
  std::array<Vec3f, kPoints> points{};   //!< found on the template's pictures
  std::array<Vec3f, kPoints> offsets{};  //!< template frame: feature point minus found point; 0 where none
  //! The face box of the template's close-up (ImageLandmarks::box). Close-ups of a scan read the
  //! points in this box carried over by the face's similarity, not in the detector's box: the
  //! detector's box moves with the picture's sampling grid, and the points with it.
  std::array<Vec3f, 2> box{};
  //! Points of the template's face (its vertices and the middles of its triangles, within 1.3
  //! eye-mouth distances of the face's middle, turned to the front) and their unit normals, in the
  //! template's frame: what the last close-up's frame lays onto a scan (surface_frame).
  std::vector<Vec3f> surface_points, surface_normals;
};

//! A face's 68 points and how it is posed, from pictures of the mesh (vertices, faces). Parts of the
//! mesh that are not connected to its main surface and small (under a twentieth of the largest
//! part's area: eyelashes, eyeballs, floating noise) are left out of the pictures.
//! `reference`: the template's (template_reference()), which gives the face's frame from the points
//! found and moves each point by its offset; null on the template itself, whose frame is the identity.
//! \throw InvalidInput on options out of range. Returns found == false when no face is detected.
ImageLandmarks find_image_landmarks(std::span<const Vec3f> vertices, std::span<const Tri> faces,
                                    const FaceDetector& detector, const TemplateReference* reference,
                                    const ImageLandmarkOptions& options = {});
//! The same, with the reference asked for once the orientation search is done (the search does not
//! need it), so that it can be computed meanwhile on another thread.
ImageLandmarks find_image_landmarks(std::span<const Vec3f> vertices, std::span<const Tri> faces,
                                    const FaceDetector& detector,
                                    const std::function<const TemplateReference*()>& reference,
                                    const ImageLandmarkOptions& options = {});

//! The template's reference (+y up, face toward +z): its 68 points found by the same pictures, and
//! the offsets to its feature points (names and vertex indices as in the template's feature file).
//! \throw SolverError when no face is found on the template or an inner point's ray misses it.
TemplateReference template_reference(const Mesh& template_mesh, std::span<const std::string> names,
                                     std::span<const std::uint32_t> vertices, const FaceDetector& detector);

//! The RMS of |t(from[i]) - to[i]| over the best three quarters of the points: a few points misread
//! on a noisy or holed scan do not count, a misplaced or mirrored face moves them all.
double trimmed_rms(const SimilarityTransform& t, std::span<const Vec3d> from, std::span<const Vec3d> to);

//! The similarity taking `reference` points onto `points` over the inner points that hit, by
//! Umeyama's least squares; `rms` gets the residual (trimmed_rms) relative to the fitted eye-to-mouth
//! distance.
//! \throw SolverError with fewer than 6 such points.
SimilarityTransform fit_points(std::span<const Vec3f> reference, const ImageLandmarks& found,
                               double* rms = nullptr);

//! A template feature point (by its name in the template's feature-point file) that the image points
//! give: the mean of points `first` and `second` (the same for one point). Names the template lacks
//! are skipped; feature points not listed come from the template aligned onto these.
struct ImageFeature {
  std::string_view name;
  int first, second;
};
std::span<const ImageFeature> image_features();

//! The distance from the midpoint of the eyes' outer corners to the midpoint of the mouth corners.
double eye_mouth_distance(std::span<const Vec3f> points);

//! A face's own frame, from the points found: its right (the subject's left: cross(up, front)), up
//! and front, and its eye-mouth distance as the unit of length.
struct FaceFrame {
  Vec3f right, up, front;
  float unit = 0;
  Vec3f to_scan(const Vec3f& local) const {
    return (right * local.x + up * local.y + front * local.z) * unit;
  }
  Vec3f to_face(const Vec3f& d) const { return Vec3f{dot(d, right), dot(d, up), dot(d, front)} / unit; }
};
FaceFrame face_frame(const ImageLandmarks& found);

//! The shape of the 51 inner points found, as the detector's correction reads it: each point's offset
//! from their centroid in the face's frame (FaceFrame, units of the eye-mouth distance), x, y, z per
//! point from kFirstInner on.
constexpr int kShapeValues = 3 * (kPoints - kFirstInner);
std::array<double, kShapeValues> shape_descriptor(std::span<const Vec3f> points, const FaceFrame& frame);

//! Where the annotated points lie from the points found, in the face's frame (FaceFrame, units of the
//! eye-mouth distance), for a face whose points found have this shape. The detector reads shaded
//! pictures without colour: a point on an outline seen at a grazing angle (the nostrils' base, seen
//! from the front) lands in front of the annotated one, and how far a lip or a lid is misread depends
//! on how the mouth and the eyes are shaped (open, stretched, closed). So the correction is a mean
//! plus a linear function of the shape's first modes (shape_descriptor, its principal components over
//! the faces it was learned from), each mode's weight bounded to what those faces spanned. Learned from
//! 3D faces annotated with the 68 points, in many expressions (benchmarks/landmark_accuracy --learn-bias
//! prints the table and its leave-one-out errors); zero for the jaw line.
std::array<Vec3f, kPoints> detector_bias(std::span<const Vec3f> points, const FaceFrame& frame);

}  // namespace skinbank::landmarks

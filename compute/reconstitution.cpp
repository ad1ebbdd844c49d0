#include "compute/reconstitution.h"

#include <cmath>
#include <string>

#include "core/errors.h"

namespace skinbank {

std::vector<Vec3d> normalized_base(const FramedBase& b) {
  const SimilarityTransform inv = b.to_scan.inverse();
  std::vector<Vec3d> out(b.base.size());
  for (std::size_t i = 0; i < b.base.size(); ++i) out[i] = inv.apply(Vec3d(b.base[i]));
  return out;
}

std::vector<Vec3d> center_face(std::span<const FramedBase> bases) {
  if (bases.empty()) throw InvalidInput("center face: no base models given");
  CenterFaceSum sum;
  for (const FramedBase& b : bases) sum.add(b);
  return sum.mean();
}

void CenterFaceSum::add(const FramedBase& b) {
  if (count_ == 0) sum_.assign(b.base.size(), Vec3d{});
  if (b.base.size() != sum_.size())
    throw InvalidInput("center face: base models differ in vertex count (" + std::to_string(b.base.size()) +
                       " vs " + std::to_string(sum_.size()) + ")");
  const std::vector<Vec3d> n = normalized_base(b);
  for (std::size_t i = 0; i < n.size(); ++i) sum_[i] += n[i];
  ++count_;
}

std::vector<Vec3d> CenterFaceSum::mean() const {
  if (count_ == 0) throw InvalidInput("center face: no base models given");
  std::vector<Vec3d> out = sum_;
  for (Vec3d& p : out) p = p / double(count_);
  return out;
}

std::vector<Vec3f> exaggerate(const FramedBase& subject, std::span<const Vec3d> center, double ef) {
  if (!std::isfinite(ef)) throw InvalidInput("exaggeration factor is not finite");
  if (center.size() != subject.base.size())
    throw InvalidInput("exaggeration: center face has " + std::to_string(center.size()) +
                       " vertices, base model " + std::to_string(subject.base.size()));
  if (ef == 0) return subject.base;
  const std::vector<Vec3d> n = normalized_base(subject);
  std::vector<Vec3f> out(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    out[i] = Vec3f(subject.to_scan.apply(n[i] + (n[i] - center[i]) * ef));
  return out;
}

std::vector<Vec3f> exaggerate(const FramedBase& subject, std::span<const Vec3d> center, double ef,
                              std::span<const double> weights) {
  if (weights.empty()) return exaggerate(subject, center, ef);
  if (weights.size() != subject.base.size())
    throw InvalidInput("exaggeration: " + std::to_string(weights.size()) + " weights for a base model of " +
                       std::to_string(subject.base.size()) + " vertices");
  for (double w : weights)
    if (!std::isfinite(w)) throw InvalidInput("exaggeration: a weight is not finite");
  if (!std::isfinite(ef)) throw InvalidInput("exaggeration factor is not finite");
  if (center.size() != subject.base.size())
    throw InvalidInput("exaggeration: center face has " + std::to_string(center.size()) +
                       " vertices, base model " + std::to_string(subject.base.size()));
  const std::vector<Vec3d> n = normalized_base(subject);
  std::vector<Vec3f> out(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    out[i] = Vec3f(subject.to_scan.apply(n[i] + (n[i] - center[i]) * (ef * weights[i])));
  return out;
}

Reconstitutor::Reconstitutor(NormalMesh domain, double offset_scale, SimilarityTransform unmapped_map)
    : domain_(std::move(domain)), offset_scale_(offset_scale), unmapped_map_(unmapped_map) {}

void Reconstitutor::evaluate(std::span<const SkinTuple> tuples, std::span<Vec3f> out) const {
  if (out.size() < tuples.size()) throw InvalidInput("reconstitute: output span too small");
  const std::uint32_t triangles = std::uint32_t(domain_.faces.size());
  for (std::size_t i = 0; i < tuples.size(); ++i) {
    const SkinTuple& t = tuples[i];
    if (!t.mapped()) continue;
    if (t.triangle >= triangles)
      throw InvalidInput("skin tuple refers to domain triangle " + std::to_string(t.triangle) + " of " +
                         std::to_string(triangles));
    out[i] = Vec3f(evaluate_tuple(domain_, t.triangle, t.u, t.v, double(t.d) * offset_scale_));
  }
}

}  // namespace skinbank

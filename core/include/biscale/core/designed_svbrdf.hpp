#pragma once
// A designed SVBRDF with an anisotropic part, for the quick start, the tests
// and the benchmarks: a brushed-metal medallion (anisotropic GGX, its
// tangents swirling around its centre) on a glossy ground (isotropic GGX),
// both under a bump normal map of small domes. The design is analytic, in
// coordinates relative to the shorter side, so a larger size is the same
// design sampled finer.
#include "biscale/core/svbrdf.hpp"

namespace biscale {

struct BrushedMedallionOptions {
  int width = 64, height = 64;
  double pixel_pitch_mm = 0.7;
  double radius = 0.38;        ///< the medallion's, as a fraction of the shorter side
  double alpha_along = 0.25;   ///< the brushed metal's GGX roughness along its tangent
  double alpha_across = 0.55;  ///< and across it
  /// How far the tangents turn from circles around the centre: by
  /// swirl_rad x (distance from the centre / radius), so circles at the
  /// centre open into a spiral at the rim.
  double swirl_rad = kPi / 4;
  double bump_deg = 8.0;  ///< the bumps' steepest tilt of the normal
  int bumps = 4;          ///< bump periods along the shorter side
  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

/// The medallion: model microfacet-ggx on every pixel (the ground's two
/// roughnesses equal), normals from the bumps, tangents along the brushing
/// (+X on the ground), each projected onto the plane normal to its normal;
/// provenance records the options.
Svbrdf brushed_medallion(const BrushedMedallionOptions& options);

}  // namespace biscale

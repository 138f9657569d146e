#pragma once
// The predicted appearance of a print, and of the SVBRDF it reproduces, as an
// orthographic camera looking along -wo sees them under distant light: one
// radiance per input pixel,
//
//   L(wo) = sum_k f(w_k, wo) E_k,
//
// where E_k is the light arriving from direction w_k (docs/conventions.md,
// "Rendering") and f is the quantity the BRDF error compares: for the
// surface, the effective BRDF of Eq. 2 of the pixel's patch with its inks'
// BRDFs, its visibility cast against its real neighbours as whole-surface
// mapping casts it (the cosine of Eq. 2 taken to each facet's normal); for
// the input, the pixel's rotated BRDF of Eq. 1 times the cosine in its
// shading frame. A pixel whose print matches its BRDF exactly therefore
// renders exactly as its input does, under any light.
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/whole_surface.hpp"

namespace biscale::mapping {

/// Distant light: directions towards it, each with what it brings.
struct Lighting {
  std::vector<Vec3> directions;  ///< unit, z > 0
  /// Per direction, linear RGB: the irradiance on a plane facing the light
  /// (a point light), or the radiance integrated over the direction's cell
  /// of solid angle (an environment).
  std::vector<Rgb> irradiance;

  /// A distant point light from `direction` (z > 0).
  static Lighting point(const Vec3& direction, const Rgb& irradiance = Rgb::Ones());
  /// The upper hemisphere of a latitude-longitude environment map (linear
  /// RGB, docs/conventions.md) integrated over the cells of `grid`: each
  /// cell's mean radiance over the map's pixels whose centres fall in it,
  /// weighted by their solid angles, times the cell's exact solid angle (so
  /// a constant map gives its value times the cell's solid angle exactly); a
  /// cell that holds no pixel centre takes the pixel under its centre.
  /// Negative values (the undershoot of lossy compression) count as 0.
  /// Throws biscale::Error for a map that is not RGB, not at least 2 x 1, or
  /// holds a value that is not finite.
  static Lighting environment(const ImageF& latlong, const ThetaPhiGrid& grid);
  /// Throws biscale::Error unless directions are unit, above the horizon,
  /// as many as the irradiances, and the irradiances finite and non-negative.
  void validate() const;
};

struct RenderOptions {
  Vec3 view{0.0, 0.0, 1.0};  ///< wo, towards the camera (z > 0)
  int neighbours = 1;        ///< as WholeSurfaceOptions::neighbours
  int subdivisions = 16;     ///< visibility sample points per facet edge
  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

/// Called with (done, total) pixels.
using RenderProgress = std::function<void(std::size_t done, std::size_t total)>;

/// The print: each pixel's patch with its facets' inks (their BRDFs the
/// gamut's interpolated basis mixtures), lit by `lighting`; width x height
/// RGB, linear. In parallel (TBB); the same on any thread count. Throws
/// biscale::Error when the surface's inks are not the gamut's.
ImageF render_surface(const Surface& surface, const gamut::Gamut& gamut, const Lighting& lighting,
                      const RenderOptions& options, const RenderProgress& progress = {});

/// The input it reproduces, rendered the same way.
ImageF render_svbrdf(const Svbrdf& svbrdf, const Lighting& lighting, const RenderOptions& options);

/// How far the print's render is from its input's.
struct RenderDifference {
  ImageF difference;          ///< predicted - input
  double relative_rms = 0.0;  ///< sqrt(sum (predicted - input)^2 / sum input^2) over pixels and channels
  double worst_pixel = 0.0;   ///< the largest such ratio of one pixel (pixels with some input)
};
/// Throws biscale::Error unless the two are RGB images of one size.
RenderDifference compare_renders(const ImageF& input, const ImageF& predicted);

}  // namespace biscale::mapping

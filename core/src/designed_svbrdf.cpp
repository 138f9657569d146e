#include "biscale/core/designed_svbrdf.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "biscale/core/error.hpp"

namespace biscale {

void BrushedMedallionOptions::validate() const {
  const auto fail = [](const std::string& what) { throw Error("brushed medallion: " + what); };
  if (width < 1 || height < 1 || width > kMaxSvbrdfSide || height > kMaxSvbrdfSide)
    fail("the size must be 1 to " + std::to_string(kMaxSvbrdfSide) + " pixels a side, not " + std::to_string(width) +
         " x " + std::to_string(height));
  if (!(pixel_pitch_mm > 0.0 && pixel_pitch_mm <= 100.0)) fail("the pixel pitch must be in (0, 100] mm");
  if (!(radius > 0.0 && radius <= 0.5)) fail("the radius must be in (0, 0.5] of the shorter side");
  for (double a : {alpha_along, alpha_across})
    if (!(a >= 0.01 && a <= 1.0)) fail("the roughnesses must be in [0.01, 1], not " + std::to_string(a));
  if (!std::isfinite(swirl_rad) || std::abs(swirl_rad) > 2.0 * kPi) fail("the swirl must be within 2 pi radians");
  if (!(bump_deg >= 0.0 && bump_deg <= 45.0)) fail("the bumps' tilt must be 0 to 45 degrees");
  if (bumps < 1 || bumps > 1000) fail("bumps must be 1 to 1000 per side");
}

Svbrdf brushed_medallion(const BrushedMedallionOptions& options) {
  options.validate();
  Svbrdf s;
  s.width = options.width;
  s.height = options.height;
  s.pixel_pitch_mm = options.pixel_pitch_mm;
  SvbrdfParameterMaps maps{&analytic_model("microfacet-ggx"), {}};
  const double side = std::min(options.width, options.height), slope = std::tan(options.bump_deg * kPi / 180.0);
  const double k = 2.0 * kPi * options.bumps / side;  // bump frequency, radians per pixel
  for (int y = 0; y < options.height; ++y)
    for (int x = 0; x < options.width; ++x) {
      // Offsets from the centre in units of the shorter side (+y down the image).
      const double px = x + 0.5, py = y + 0.5;
      const double u = (px - 0.5 * options.width) / side, v = (py - 0.5 * options.height) / side,
                   rho = std::hypot(u, v);
      const bool metal = rho <= options.radius;
      // Kd, f0, alpha_x, alpha_y: gold-like brushed metal; a dark red glaze.
      const double values[8] = {metal ? 0.02 : 0.18,
                                metal ? 0.015 : 0.04,
                                metal ? 0.01 : 0.03,
                                metal ? 0.62 : 0.3,
                                metal ? 0.48 : 0.3,
                                metal ? 0.3 : 0.3,
                                metal ? options.alpha_along : 0.35,
                                metal ? options.alpha_across : 0.35};
      for (double value : values) maps.values.push_back(float(value));
      const Vec3 n =
          Vec3(-slope * std::cos(k * px) * std::sin(k * py), -slope * std::sin(k * px) * std::cos(k * py), 1.0)
              .normalized();
      // The brushing: circles around the centre, turned by the swirl.
      const double angle = metal ? std::atan2(v, u) + 0.5 * kPi + options.swirl_rad * rho / options.radius : 0.0;
      const Vec3 along(std::cos(angle), std::sin(angle), 0.0);
      const Vec3 t = (along - along.dot(n) * n).normalized();
      s.normals.push_back(n.cast<float>());
      s.tangents.push_back(t.cast<float>());
    }
  s.reflectance = std::move(maps);
  s.provenance = {{"generator", "biscale svbrdf design (core/designed_svbrdf.hpp, brushed_medallion)"},
                  {"radius", options.radius},
                  {"alpha_along", options.alpha_along},
                  {"alpha_across", options.alpha_across},
                  {"swirl_rad", options.swirl_rad},
                  {"bump_deg", options.bump_deg},
                  {"bumps", options.bumps}};
  validate_svbrdf(s, "brushed medallion");
  return s;
}

}  // namespace biscale

#include "biscale/mapping/render.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <string>

#include "biscale/core/brdf_error.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

// The lights as incident directions and the view as the one outgoing
// direction: f on this domain is one row per light. (Weights are unused.)
AngularDomain lighting_domain(const Lighting& lighting, const Vec3& view) {
  AngularDomain d;
  d.incident.directions = lighting.directions;
  d.incident.weights.assign(lighting.directions.size(), 1.0);
  d.outgoing.directions = {view};
  d.outgoing.weights = {1.0};
  return d;
}

Rgb lit(const BrdfSamples& f, const Lighting& lighting) {
  Rgb sum = Rgb::Zero();
  for (std::size_t k = 0; k < lighting.directions.size(); ++k)
    sum += f.row(Eigen::Index(k)).transpose() * lighting.irradiance[k];
  return sum;
}

// Each pixel by `shade(x, y)`, in parallel, with progress.
template <typename Shade>
ImageF render_pixels(int width, int height, const Shade& shade, const RenderProgress& progress) {
  ImageF image(width, height, 3);
  const std::size_t n_pixels = std::size_t(width) * std::size_t(height);
  std::atomic<std::size_t> done{0};
  std::mutex report;
  tbb::parallel_for(std::size_t(0), n_pixels, [&](std::size_t p) {
    const int x = int(p % std::size_t(width)), y = int(p / std::size_t(width));
    const Rgb radiance = shade(x, y);
    for (int c = 0; c < 3; ++c) image.at(x, y, c) = float(radiance[c]);
    const std::size_t d = ++done;
    if (progress) {
      const std::lock_guard lock(report);
      progress(d, n_pixels);
    }
  });
  return image;
}

}  // namespace

Lighting Lighting::point(const Vec3& direction, const Rgb& irradiance) {
  Lighting l{{direction}, {irradiance}};
  l.validate();
  return l;
}

Lighting Lighting::environment(const ImageF& map, const ThetaPhiGrid& grid) {
  grid.validate("environment grid");
  if (map.channels != 3 || map.width < 2 || map.height < 1)
    throw Error("environment map: expected an RGB latitude-longitude map of at least 2 x 1 pixels, not " +
                std::to_string(map.width) + " x " + std::to_string(map.height) + " with " +
                std::to_string(map.channels) + " channels");
  const int cells = grid.size();
  std::vector<Rgb> sum(std::size_t(cells), Rgb::Zero());
  std::vector<double> weight(std::size_t(cells), 0.0);
  const double du = 2.0 * kPi / map.width, dv = kPi / map.height;
  for (int v = 0; v < map.height; ++v) {
    const double theta = (v + 0.5) * dv;
    if (theta >= 0.5 * kPi) break;
    const double solid_angle = du * (std::cos(v * dv) - std::cos((v + 1) * dv));
    const int it = std::min(grid.n_theta - 1, int(theta / grid.theta_step()));
    for (int u = 0; u < map.width; ++u) {
      const int ip = std::min(grid.n_phi - 1, int((u + 0.5) * du / grid.phi_step()));
      const std::size_t k = std::size_t(grid.index(it, ip));
      for (int c = 0; c < 3; ++c) {
        const float value = map.at(u, v, c);
        if (!std::isfinite(value))
          throw Error("environment map: pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") channel " +
                      std::to_string(c) + " is " + std::to_string(value) + "; radiance must be finite");
        sum[k][c] += solid_angle * std::max(value, 0.0f);
      }
      weight[k] += solid_angle;
    }
  }
  Lighting l;
  for (int k = 0; k < cells; ++k) {
    const int it = k / grid.n_phi, ip = k % grid.n_phi;
    Rgb mean = Rgb::Zero();
    if (weight[std::size_t(k)] > 0.0) {
      mean = sum[std::size_t(k)] / weight[std::size_t(k)];
    } else {
      const int u = std::min(map.width - 1, int(grid.phi(ip) / du)),
                v = std::min(map.height - 1, int(grid.theta(it) / dv));
      for (int c = 0; c < 3; ++c) mean[c] = std::max(map.at(u, v, c), 0.0f);
    }
    l.directions.push_back(grid.direction(k));
    l.irradiance.push_back(mean * grid.solid_angle(it));
  }
  l.validate();
  return l;
}

void Lighting::validate() const {
  if (directions.empty() || directions.size() != irradiance.size())
    throw Error("lighting: " + std::to_string(directions.size()) + " directions and " +
                std::to_string(irradiance.size()) + " irradiances; expected as many, at least one");
  for (std::size_t k = 0; k < directions.size(); ++k) {
    const Vec3& w = directions[k];
    if (!(std::abs(w.norm() - 1.0) < 1e-9) || !(w.z() > 0.0))
      throw Error("lighting: direction " + std::to_string(k) + " (" + std::to_string(w.x()) + ", " +
                  std::to_string(w.y()) + ", " + std::to_string(w.z()) + ") is not a unit vector above the horizon");
    if (!irradiance[k].isFinite().all() || (irradiance[k] < 0.0).any())
      throw Error("lighting: direction " + std::to_string(k) + "'s irradiance must be finite and >= 0");
  }
}

void RenderOptions::validate() const {
  if (!(std::abs(view.norm() - 1.0) < 1e-9) || !(view.z() > 0.0))
    throw Error("render: the view direction (" + std::to_string(view.x()) + ", " + std::to_string(view.y()) + ", " +
                std::to_string(view.z()) + ") is not a unit vector above the horizon");
  if (neighbours < 0 || neighbours > 8)
    throw Error("render: neighbours must be 0 to 8, not " + std::to_string(neighbours));
  if (subdivisions < 1 || subdivisions > 64)
    throw Error("render: subdivisions must be 1 to 64, not " + std::to_string(subdivisions));
}

ImageF render_surface(const Surface& s, const gamut::Gamut& gamut, const Lighting& lighting,
                      const RenderOptions& options, const RenderProgress& progress) {
  lighting.validate();
  options.validate();
  s.validate();
  const auto& basis = gamut.data().basis;
  if (s.terms != int(basis.size()) || s.channels != int(gamut.data().channels.size()))
    throw Error("render: the surface's " + std::to_string(s.terms) + " terms and " + std::to_string(s.channels) +
                " ink channels are not the gamut's " + std::to_string(basis.size()) + " and " +
                std::to_string(gamut.data().channels.size()));
  const AngularDomain domain = lighting_domain(lighting, options.view);
  const int facets = s.geometry.facet_count(), terms = s.terms;
  const std::size_t nc = std::size_t(s.channels);
  // Each ink combination's basis weights, interpolated once: prints use few.
  std::map<gamut::InkValues, Eigen::VectorXd, gamut::InkOrder> ink_weights;
  for (std::size_t f = 0; f + nc <= s.inks.size(); f += nc) {
    gamut::InkValues ink(s.inks.begin() + std::ptrdiff_t(f), s.inks.begin() + std::ptrdiff_t(f + nc));
    if (!ink_weights.contains(ink)) ink_weights.emplace(ink, gamut.weights_of(ink).weights);
  }
  const double beyond = s.beyond_print_mm();
  const auto shade = [&](int x, int y) {
    const HeightField field = s.patch_field(x, y);
    const FacetVisibility visibility(field, s.surroundings(x, y, options.neighbours, beyond), domain,
                                     {options.subdivisions});
    Eigen::MatrixXd weights(facets, terms);
    const std::size_t first = (std::size_t(y) * std::size_t(s.width) + std::size_t(x)) * std::size_t(facets) * nc;
    for (int f = 0; f < facets; ++f) {
      const auto ink = s.inks.begin() + std::ptrdiff_t(first + std::size_t(f) * nc);
      weights.row(f) = ink_weights.at(gamut::InkValues(ink, ink + std::ptrdiff_t(nc))).transpose();
    }
    return lit(effective_brdf(field, visibility, domain, basis, weights), lighting);
  };
  return render_pixels(s.width, s.height, shade, progress);
}

ImageF render_svbrdf(const Svbrdf& svbrdf, const Lighting& lighting, const RenderOptions& options) {
  lighting.validate();
  options.validate();
  const AngularDomain domain = lighting_domain(lighting, options.view);
  const auto shade = [&](int x, int y) { return lit(sample_brdf(svbrdf.rotated_brdf_at(x, y), domain), lighting); };
  return render_pixels(svbrdf.width, svbrdf.height, shade, {});
}

RenderDifference compare_renders(const ImageF& input, const ImageF& predicted) {
  if (input.channels != 3 || predicted.channels != 3 || input.width != predicted.width ||
      input.height != predicted.height)
    throw Error("render: the input's render is " + std::to_string(input.width) + " x " + std::to_string(input.height) +
                ", the print's " + std::to_string(predicted.width) + " x " + std::to_string(predicted.height));
  RenderDifference r{predicted};
  double num = 0.0, den = 0.0;
  for (int y = 0; y < input.height; ++y)
    for (int x = 0; x < input.width; ++x) {
      double d2 = 0.0, i2 = 0.0;
      for (int c = 0; c < 3; ++c) {
        const double d = double(r.difference.at(x, y, c) -= input.at(x, y, c));
        d2 += d * d;
        i2 += double(input.at(x, y, c)) * input.at(x, y, c);
      }
      num += d2;
      den += i2;
      if (i2 > 0.0) r.worst_pixel = std::max(r.worst_pixel, std::sqrt(d2 / i2));
    }
  r.relative_rms = den > 0.0 ? std::sqrt(num / den) : 0.0;
  return r;
}

}  // namespace biscale::mapping

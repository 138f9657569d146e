#include "biscale/core/brdf_slice.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "biscale/core/error.hpp"

namespace biscale {

std::optional<Vec3> slice_direction(int x, int y, int size) {
  const double u = (2.0 * x + 1.0) / size - 1.0, v = 1.0 - (2.0 * y + 1.0) / size;
  const double r2 = u * u + v * v;
  if (r2 >= 1.0) return std::nullopt;
  return Vec3(u, v, std::sqrt(1.0 - r2));
}

ImageF render_slice(const CosineWeightedFunction& f, const Vec3& wo, int size) {
  if (size < 2 || size > 8192) throw Error("slice size " + std::to_string(size) + " must be in 2..8192");
  ImageF image(size, size, 3);
  tbb::parallel_for(0, size, [&](int y) {
    for (int x = 0; x < size; ++x)
      if (const auto wi = slice_direction(x, y, size)) {
        const Rgb value = f(*wi, wo);
        for (int c = 0; c < 3; ++c) image.at(x, y, c) = float(value[c]);
      }
  });
  return image;
}

double auto_exposure(const ImageF& image) {
  // Per-pixel maximum over channels, so that clipping does not bleach colours.
  std::vector<float> values;
  values.reserve(std::size_t(image.width) * image.height);
  for (std::size_t p = 0; p + image.channels <= image.data.size(); p += image.channels) {
    const float v = *std::max_element(image.data.begin() + std::ptrdiff_t(p),
                                      image.data.begin() + std::ptrdiff_t(p + image.channels));
    if (v > 0.0f && std::isfinite(v)) values.push_back(v);
  }
  if (values.empty()) return 1.0;
  const std::size_t k = std::min(values.size() - 1, std::size_t(0.99 * double(values.size())));
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
  return 1.0 / double(values[k]);
}
}  // namespace biscale

#pragma once
// 2D slices of a BRDF for looking at: a fixed view direction and every light
// direction of the hemisphere, as in paper Figs. 3 and 9.
#include <functional>
#include <optional>

#include "biscale/core/geometry.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale {

/// f(wi, wo): a BRDF times the cosine of wi in its own frame.
using CosineWeightedFunction = std::function<Rgb(const Vec3& wi, const Vec3& wo)>;

/// A size x size RGB image of f(wi, wo) for fixed `wo` over all wi, with wi
/// laid out by orthographic projection of the hemisphere onto the disk:
/// pixel (x, y) shows wi = (u, v, sqrt(1 - u^2 - v^2)) with
/// u = (2x + 1) / size - 1 (+X to the right) and v = 1 - (2y + 1) / size
/// (+Y up). Pixels outside the disk are zero. Rows are evaluated in parallel
/// (TBB); the result does not depend on the thread count.
ImageF render_slice(const CosineWeightedFunction& f, const Vec3& wo, int size);

/// The light direction pixel (x, y) of a size x size slice shows, as above;
/// nothing for pixels outside the disk.
std::optional<Vec3> slice_direction(int x, int y, int size);

/// The exposure that maps the 99th percentile of the non-zero pixels'
/// largest channel to 1, for PNGs that show diffuse parts unclipped and in
/// colour while the brightest 1% (specular peaks) saturate; 1 for a black image.
double auto_exposure(const ImageF& image);

}  // namespace biscale

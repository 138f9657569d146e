#pragma once
// Shading-frame mapping (paper Sec. 4.2, Fig. 5): the patch of a pixel's
// unrotated BRDF (BRDF mapping, Sec. 4.1) rotated into the pixel's shading
// frame, resampled on the axis-aligned grid, and refined against the rotated
// BRDF (Eq. 9) by the same alternation.
//
// A rotated patch is an area of one rotated BRDF: its mean plane is the
// frame's tangent plane, so it tiles periodically up to a ramp (height_field.hpp)
// and its visibility is cast against that tilted tiling. The ramp is the
// frame's and stays fixed; the relief above it is what the alternation fits
// and what the height range limit bounds.
#include "biscale/core/geometry.hpp"
#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping {

/// The ramp of a patch whose mean plane has normal `normal` (z > 0): the
/// plane n . p = 0 rises by -n_x / n_z and -n_y / n_z per millimetre.
Ramp frame_ramp(const PatchGeometry& geometry, const Vec3& normal);

/// The frame of normal `normal` that the smallest rotation (about z x n)
/// reaches from the identity. An isotropic BRDF's tangent is free; in this
/// frame its patch turns least, so its resampling changes it least.
ShadingFrame least_turned_frame(const Vec3& normal);

/// Fig. 5 (a, b): `patch`, whose mean plane is the tangent plane of `from`
/// (the identity for an unrotated patch), rotated about its centre into
/// `frame` (from's axes onto frame's) and resampled on the axis-aligned
/// grid. Each vertex takes the height of the topmost rotated facet above or
/// below it; outside the rotated patch's projection, that of the nearest
/// point of it (the paper's rule). Each cell is split along the diagonal
/// (height_field.hpp) nearer in direction to the rotated diagonal above its
/// centre, so that a quarter turn maps a patch exactly; each facet takes the
/// weights of the rotated facet under its centroid, found the same way. The
/// resampled relief is then made to tile: vertices that the tiling makes one
/// (opposite edges, the four corners) take their mean relief, on the frame's
/// ramp. Throws biscale::Error when the frame's normal is not above the
/// base plane (n_z >= 0.01).
BiscalePatch rotate_patch(const BiscalePatch& patch, const ShadingFrame& frame, const ShadingFrame& from = {});

/// `options` for the alternation from a stage-1 patch turned into a frame:
/// their frame_patience and frame_rounds as the patience and most rounds.
BrdfMappingOptions turned_start_options(const BrdfMappingOptions& options);

/// Stage 2 for one pixel: rotate_patch of its unrotated patch, then
/// refine_patch against `rotated_target`, the pixel's BRDF in its frame
/// (RotatedBrdf) sampled on the mapping domains, with turned_start_options;
/// restarted with the next seeds, up to frame_starts alternations, while its
/// best error exceeds frame_restart_ratio times `unrotated_error` (the
/// unrotated patch's error against the unrotated BRDF). The result's
/// `starts` and `seed` say how many ran and which was kept.
BrdfMappingResult map_shading_frame(const BiscalePatch& unrotated, double unrotated_error, const ShadingFrame& frame,
                                    const MappingTarget& rotated_target, std::span<const CookTorrance> basis,
                                    const BrdfMappingOptions& options, const MappingDomains& domains);

}  // namespace biscale::mapping

#pragma once
// refine_patch and map_shading_frame without their last step, for callers
// that measure the patch themselves: the SVBRDF pipeline measures every
// representative on its cluster's shared design, whose visibility is the one
// that step would cast.
#include <functional>
#include <span>

#include "biscale/core/brdf_models.hpp"
#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping::detail {

/// refine_patch's weights/heights alternation (Eq. 9) and its result, but for
/// `error`: not measured, left NaN.
BrdfMappingResult alternate(BiscalePatch start, const MappingTarget& target, std::span<const CookTorrance> basis,
                            const BrdfMappingOptions& options, const MappingDomains& domains);

/// The alternations a turned start has run: how many, and the best of them
/// (the first on ties); what a checkpoint keeps between them.
struct TurnedStarts {
  int done = 0;
  BrdfMappingResult best;
};

/// The same from a stage-1 patch turned into its shading frame, with
/// turned_start_options: restarted from `turned` with the next seeds
/// (options.seed + 1, ...) while the best fit error exceeds
/// frame_restart_ratio times `unrotated_error`, the unrotated patch's error,
/// up to frame_starts alternations; the best of them (the first on ties).
/// Goes on from `resume` (the alternations a killed run had finished) and
/// hands `after_each` the tally after every alternation, so that a
/// checkpoint loses at most one.
BrdfMappingResult alternate_turned(const BiscalePatch& turned, double unrotated_error, const MappingTarget& target,
                                   std::span<const CookTorrance> basis, const BrdfMappingOptions& options,
                                   const MappingDomains& domains, TurnedStarts resume = {},
                                   const std::function<void(const TurnedStarts&)>& after_each = {});

}  // namespace biscale::mapping::detail

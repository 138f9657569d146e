#pragma once
// refine_patch without its last step, for callers that measure the patch
// themselves: the SVBRDF pipeline measures every representative on its
// cluster's shared design, whose visibility is the one that step would cast.
#include <span>

#include "biscale/core/brdf_models.hpp"
#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping::detail {

/// refine_patch's weights/heights alternation (Eq. 9) and its result, but for
/// `error`: not measured, left NaN.
BrdfMappingResult alternate(BiscalePatch start, const MappingTarget& target, std::span<const CookTorrance> basis,
                            const BrdfMappingOptions& options, const MappingDomains& domains);

}  // namespace biscale::mapping::detail

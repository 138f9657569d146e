#pragma once
// Subsampling for BRDF mapping (paper Sec. 4.1): k-means over the input
// BRDFs, k growing until every cluster is tight; only each cluster's
// representative is mapped from scratch, its members start from the
// representative's patch and are refined.
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping {

struct ClusterOptions {
  /// Any two BRDFs of a cluster differ by less than this (core relative
  /// error): k grows until every member is within half of it of its
  /// representative, so by the triangle inequality any two are within about it.
  double max_difference = 0.01;
  std::uint64_t seed = 1;  ///< k-means++ seeding
  int member_rounds = 2;   ///< refinement rounds of a member from its representative's patch
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

struct BrdfClusters {
  std::vector<int> label;           ///< per BRDF, its cluster
  std::vector<int> representative;  ///< per cluster, the member nearest its centre
};

/// Clusters BRDFs sampled (cosine-weighted) on `domain`, deterministic for a seed.
BrdfClusters cluster_brdfs(std::span<const BrdfSamples> brdfs, const AngularDomain& domain,
                           const ClusterOptions& options);

/// Called with (done, total) as mappings finish.
using MappingProgress = std::function<void(std::size_t, std::size_t)>;

/// Maps every target: representatives by map_brdf, members by refine_patch
/// from their representative's patch with options.member_rounds rounds. In
/// parallel (TBB); the results do not depend on the thread count.
std::vector<BrdfMappingResult> map_brdfs(std::span<const MappingTarget> targets, const BrdfClusters& clusters,
                                         std::span<const CookTorrance> basis, const BrdfMappingOptions& options,
                                         const ClusterOptions& cluster_options, const MappingDomains& domains,
                                         const MappingProgress& progress = {});

}  // namespace biscale::mapping

#include <gtest/gtest.h>

#include "../common/mapping_fixtures.hpp"
#include "biscale/mapping/brdf_clusters.hpp"
#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

TEST(BrdfClusters, GroupsNearCopiesAndSeparatesDistinctBrdfs) {
  const AngularDomain domain = AngularDomain::from_grid({3, 12});
  const std::vector<CookTorrance> kinds = {{Rgb(0.3, 0.1, 0.05), Rgb(0.2, 0.2, 0.2), 0.4, 0.9},
                                           {Rgb(0.02, 0.02, 0.02), Rgb(0.9, 0.85, 0.8), 0.15, 0.8},
                                           {Rgb(0.05, 0.2, 0.4), Rgb(0.5, 0.5, 0.6), 0.25, 0.7}};
  std::vector<BrdfSamples> brdfs;
  for (int copy = 0; copy < 5; ++copy)
    for (const CookTorrance& k : kinds) {
      CookTorrance c = k;
      c.kd *= 1.0 + 0.0005 * copy;  // 0.2% apart at most
      brdfs.push_back(sample_brdf(Brdf(c), domain));
    }
  const BrdfClusters c = cluster_brdfs(brdfs, domain, {});
  ASSERT_EQ(c.representative.size(), 3u);
  for (std::size_t i = 0; i < brdfs.size(); ++i) {
    EXPECT_EQ(c.label[i], c.label[i % 3]) << "copy " << i;
    EXPECT_EQ(c.label[std::size_t(c.representative[std::size_t(c.label[i])])], c.label[i]);
  }
  // A tighter threshold splits the copies.
  EXPECT_GT(cluster_brdfs(brdfs, domain, {0.0004, 1, 1}).representative.size(), 3u);
}

TEST(BrdfClusters, MembersStartFromTheirRepresentative) {
  const BrdfMappingOptions options = quick_options();
  const MappingDomains domains(options);
  const BiscalePatch a = random_material(11);
  BiscalePatch a2 = a;
  a2.weights *= 0.999;
  const std::vector<MappingTarget> targets = {target_of(a, domains), target_of(a2, domains),
                                              target_of(random_material(12), domains)};
  std::vector<BrdfSamples> samples;
  for (const auto& t : targets) samples.push_back(t.init);
  const BrdfClusters clusters = cluster_brdfs(samples, domains.init, {});
  ASSERT_EQ(clusters.representative.size(), 2u);
  std::size_t calls = 0;
  const auto results =
      map_brdfs(targets, clusters, basis(), options, {}, domains, [&](std::size_t done, std::size_t total) {
        ++calls;
        EXPECT_LE(done, total);
      });
  EXPECT_EQ(calls, 3u);
  const std::size_t rep = std::size_t(clusters.representative[std::size_t(clusters.label[0])]);
  const std::size_t member = rep == 0 ? 1 : 0;
  // The member's start is its representative's patch: it begins near that
  // patch's error and ends no worse.
  EXPECT_LE(results[member].fit_error, results[member].initial_error);
  EXPECT_LT(results[member].initial_error, results[rep].fit_error + 0.01);
}

}  // namespace
}  // namespace biscale::mapping

#include "biscale/mapping/brdf_clusters.hpp"

#include <tbb/parallel_for.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <opencv2/core.hpp>

#include "biscale/core/error.hpp"

namespace biscale::mapping {
namespace {

// Features whose Euclidean distance is the metric's numerator.
cv::Mat features(std::span<const BrdfSamples> brdfs, const AngularDomain& domain) {
  const std::size_t pairs = domain.pair_count(), ni = domain.incident.size();
  cv::Mat out(int(brdfs.size()), int(3 * pairs), CV_32F);
  for (std::size_t b = 0; b < brdfs.size(); ++b) {
    if (std::size_t(brdfs[b].rows()) != pairs) throw Error("clustering: BRDF samples do not match the domain");
    float* row = out.ptr<float>(int(b));
    for (std::size_t p = 0; p < pairs; ++p) {
      const double w = std::sqrt(domain.pair_weight(p % ni, p / ni));
      for (int c = 0; c < 3; ++c) row[3 * p + std::size_t(c)] = float(w * brdfs[b](Eigen::Index(p), c));
    }
  }
  return out;
}

}  // namespace

void ClusterOptions::validate() const {
  if (!(max_difference > 0.0 && max_difference < 1.0))
    throw Error("cluster options: max_difference must be in (0, 1), not " + std::to_string(max_difference));
  if (member_rounds < 1 || member_rounds > 1000)
    throw Error("cluster options: member_rounds must be 1 to 1000, not " + std::to_string(member_rounds));
}

BrdfClusters cluster_brdfs(std::span<const BrdfSamples> brdfs, const AngularDomain& domain,
                           const ClusterOptions& options) {
  options.validate();
  if (brdfs.empty()) throw Error("clustering: no BRDFs");
  const cv::Mat data = features(brdfs, domain);
  const int n = data.rows;
  // k-means with k clusters; `tight` says whether it meets the bound.
  const auto attempt = [&](int k, bool& tight) {
    BrdfClusters c;
    c.label.assign(std::size_t(n), 0);
    cv::Mat centers;
    if (k > 1) {
      cv::Mat labels;
      cv::theRNG().state = options.seed;  // cv::kmeans seeds from OpenCV's generator
      cv::kmeans(data, k, labels, cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 20, 1e-6), 1,
                 cv::KMEANS_PP_CENTERS, centers);
      for (int i = 0; i < n; ++i) c.label[std::size_t(i)] = labels.at<int>(i);
    } else {
      cv::reduce(data, centers, 0, cv::REDUCE_AVG);
    }
    // Representative: the member nearest the centre; tight when all members
    // are within half the allowed difference of it (relative to the member).
    std::vector<double> best(std::size_t(k), std::numeric_limits<double>::infinity());
    c.representative.assign(std::size_t(k), -1);
    for (int i = 0; i < n; ++i) {
      const int l = c.label[std::size_t(i)];
      if (const double d = cv::norm(data.row(i), centers.row(l), cv::NORM_L2SQR); d < best[std::size_t(l)]) {
        best[std::size_t(l)] = d;
        c.representative[std::size_t(l)] = i;
      }
    }
    tight = true;
    for (int i = 0; i < n && tight; ++i) {
      const int r = c.representative[std::size_t(c.label[std::size_t(i)])];
      const double norm = cv::norm(data.row(i));
      const double diff = cv::norm(data.row(i), data.row(r));
      tight = norm > 0.0 ? diff / norm < 0.5 * options.max_difference : diff == 0.0;
    }
    // Empty clusters (k-means can leave some) are dropped and labels renumbered.
    std::vector<int> renumber(std::size_t(k), -1);
    BrdfClusters out;
    for (int l = 0; l < k; ++l)
      if (c.representative[std::size_t(l)] >= 0) {
        renumber[std::size_t(l)] = int(out.representative.size());
        out.representative.push_back(c.representative[std::size_t(l)]);
      }
    for (int l : c.label) out.label.push_back(renumber[std::size_t(l)]);
    return out;
  };
  // k doubles until the clusters are tight, then the smallest tight k in
  // the last doubling is found by bisection.
  bool tight = false;
  int k = 1;
  BrdfClusters best = attempt(k, tight);
  while (!tight && k < n) {
    k = std::min(n, 2 * k);
    best = attempt(k, tight);
  }
  for (int lo = k / 2 + 1, hi = k - 1; lo <= hi;) {
    const int mid = (lo + hi) / 2;
    bool ok = false;
    BrdfClusters c = attempt(mid, ok);
    if (ok) {
      best = std::move(c);
      hi = mid - 1;
    } else {
      lo = mid + 1;
    }
  }
  return best;
}

std::vector<BrdfMappingResult> map_brdfs(std::span<const MappingTarget> targets, const BrdfClusters& clusters,
                                         std::span<const CookTorrance> basis, const BrdfMappingOptions& options,
                                         const ClusterOptions& cluster_options, const MappingDomains& domains,
                                         const MappingProgress& progress) {
  if (clusters.label.size() != targets.size()) throw Error("BRDF mapping: the clusters do not match the targets");
  cluster_options.validate();
  std::vector<BrdfMappingResult> results(targets.size());
  std::atomic<std::size_t> done{0};
  std::mutex report;
  const auto finished = [&] {
    const std::size_t d = ++done;
    if (progress) {
      const std::lock_guard lock(report);
      progress(d, targets.size());
    }
  };
  const auto& reps = clusters.representative;
  tbb::parallel_for(std::size_t(0), reps.size(), [&](std::size_t c) {
    const std::size_t r = std::size_t(reps[c]);
    results[r] = map_brdf(targets[r], basis, options, domains);
    finished();
  });
  BrdfMappingOptions member = options;
  member.max_rounds = cluster_options.member_rounds;
  tbb::parallel_for(std::size_t(0), targets.size(), [&](std::size_t i) {
    const std::size_t r = std::size_t(reps[std::size_t(clusters.label[i])]);
    if (r == i) return;
    results[i] = refine_patch(results[r].patch, targets[i], basis, member, domains);
    finished();
  });
  return results;
}

}  // namespace biscale::mapping

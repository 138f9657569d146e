#include "biscale/reconstruct/tile_fit.hpp"

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "biscale/capture/linear_light.hpp"
#include "biscale/core/error.hpp"

namespace biscale::reconstruct {
namespace {

using capture::LightNode;

// One (pixel, frame) observation: its quadrature nodes are fixed for the
// solve, so the model is a weighted sum of Cook-Torrance values.
struct Observation {
  std::vector<LightNode> nodes;
  Vec3 wo;
  Rgb scale;  // radiometric scale x vignetting x light radiance
  Rgb value;
  Rgb sigma;  // residual scale
};

struct TraceResidual {
  const Observation* o;
  template <typename T>
  bool operator()(const T* const v, T* r) const {
    Eigen::Array<T, 3, 1> sum = Eigen::Array<T, 3, 1>::Constant(T(0.0));
    for (const LightNode& n : o->nodes) sum += CookTorrance::cook_torrance(v, n.wi, o->wo) * n.weight;
    for (int c = 0; c < 3; ++c) r[c] = (sum[c] * o->scale[c] - o->value[c]) / o->sigma[c];
    return true;
  }
};

std::vector<Observation> observations(const capture::Rig& rig, const TileTraces& t, const std::vector<int>& pixels,
                                      double alpha, const FitOptions& options) {
  std::vector<Observation> obs;
  std::vector<LightNode> buffer(std::size_t(2 * options.nodes_per_side));
  double mean = 0.0;
  int count = 0;
  for (int p : pixels)
    for (std::size_t f = 0; f < rig.positions.size(); ++f)
      if (t.valid[std::size_t(p)][f]) {
        mean += t.values[std::size_t(p)][f].mean();
        ++count;
      }
  mean = count ? mean / count : 1.0;
  for (int p : pixels) {
    const PixelSample& px = t.pixels[std::size_t(p)];
    for (std::size_t f = 0; f < rig.positions.size(); ++f) {
      if (!t.valid[std::size_t(p)][f]) continue;
      Observation ob;
      const int n = capture::linear_light_nodes(alpha, px.world_mm, px.view, rig.light, rig.positions[f],
                                                options.nodes_per_side, buffer);
      ob.nodes.assign(buffer.begin(), buffer.begin() + n);
      ob.wo = px.view;
      ob.scale = options.radiometric_scale * px.vignetting * rig.light.radiance;
      ob.value = t.values[std::size_t(p)][f];
      // Relative noise with a floor, so that dark parts of a trace still count.
      ob.sigma = options.noise * (ob.value.max(0.0) + 0.05 * mean);
      obs.push_back(std::move(ob));
    }
  }
  return obs;
}

// Model value of one observation for parameters v (double), per unit kd/ks.
Rgb model(const Observation& ob, const double* v) {
  Rgb sum = Rgb::Zero();
  for (const LightNode& n : ob.nodes) sum += CookTorrance::cook_torrance(v, n.wi, ob.wo) * n.weight;
  return sum * ob.scale;
}

}  // namespace

void FitOptions::validate() const {
  const auto fail = [](const std::string& field, double value, const std::string& range) {
    throw Error("tile fit options: " + field + " must be " + range + ", not " + std::to_string(value));
  };
  if (!(radiometric_scale > 0.0 && std::isfinite(radiometric_scale)))
    fail("radiometric_scale", radiometric_scale, "positive and finite");
  if (max_pixels < 1 || max_pixels > 4096) fail("max_pixels", max_pixels, "1 to 4096");
  if (nodes_per_side < 1 || nodes_per_side > 256) fail("nodes_per_side", nodes_per_side, "1 to 256");
  if (!(noise > 0.0 && noise < 1.0)) fail("noise", noise, "in (0, 1)");
  if (max_iterations < 1 || max_iterations > 100000) fail("max_iterations", max_iterations, "1 to 100000");
  if (fixed_f0 && !(*fixed_f0 >= 0.0 && *fixed_f0 <= 1.0)) fail("fixed_f0", *fixed_f0, "in [0, 1]");
}

TileFit fit_tile(const capture::Rig& rig, const TileTraces& traces, const FitOptions& options) {
  options.validate();
  TileFit fit;
  const int n_pixels = int(traces.pixels.size());
  std::vector<int> used;
  const int want = std::min(n_pixels, options.max_pixels);
  for (int k = 0; k < want; ++k) used.push_back(int((k + 0.5) * n_pixels / want));
  fit.pixels_used = want;
  if (want < 2) fit.flags.push_back("few-pixels");
  if (want == 0) return fit;

  std::size_t invalid = 0, total = 0;
  for (int p : used)
    for (bool v : traces.valid[std::size_t(p)]) {
      invalid += !v;
      ++total;
    }
  if (invalid > total / 10) fit.flags.push_back("saturated");

  double v[8] = {0.1, 0.1, 0.1, 0.5, 0.5, 0.5, 0.2, options.fixed_f0.value_or(0.9)};
  std::vector<Observation> obs = observations(rig, traces, used, v[6], options);
  fit.observations = int(obs.size());
  if (obs.size() < 8) {
    fit.flags.push_back("low-signal");
    return fit;
  }
  // Initialization: kd from the trace floor (the Lambertian response), ks
  // from the peak above it.
  {
    const double lambert[8] = {1, 1, 1, 0, 0, 0, 0.2, v[7]};
    const double glossy[8] = {0, 0, 0, 1, 1, 1, 0.2, v[7]};
    for (int c = 0; c < 3; ++c) {
      double floor = std::numeric_limits<double>::infinity(), peak = 0.0;
      for (const Observation& ob : obs) {
        const double l = model(ob, lambert)[c];
        if (l > 0) floor = std::min(floor, ob.value[c] / l);
      }
      v[c] = std::clamp(std::isfinite(floor) ? floor : 0.1, 0.0, 1.0);
      for (const Observation& ob : obs) {
        const double g = model(ob, glossy)[c];
        if (g > 0) peak = std::max(peak, (ob.value[c] - v[c] * model(ob, lambert)[c]) / g);
      }
      v[3 + c] = std::clamp(peak, 0.01, 1.0);
    }
  }
  double signal = 0.0;
  for (const Observation& ob : obs) signal = std::max(signal, ob.value.maxCoeff());
  if (!(signal > 0.0)) fit.flags.push_back("low-signal");

  const ParamInfo* info = CookTorrance::info().params.data();
  for (int round = 0; round < 2; ++round) {
    ceres::Problem problem;
    for (const Observation& ob : obs)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TraceResidual, 3, 8>(new TraceResidual{&ob}),
                               new ceres::CauchyLoss(3.0), v);
    if (options.fixed_f0) problem.SetManifold(v, new ceres::SubsetManifold(8, {7}));
    for (int k = 0; k < 7 + !options.fixed_f0; ++k) {
      const ParamInfo& p = k < 3 ? info[0] : k < 6 ? info[1] : k == 6 ? info[2] : info[3];
      problem.SetParameterLowerBound(v, k, std::max(p.min, k == 6 ? 0.01 : 0.0));
      problem.SetParameterUpperBound(v, k, p.max);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = options.max_iterations;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    fit.converged = summary.termination_type == ceres::CONVERGENCE;
    fit.cost = summary.final_cost;
    // Re-place the quadrature nodes for the fitted roughness when it moved.
    if (round == 0 && std::abs(v[6] - 0.2) > 0.02)
      obs = observations(rig, traces, used, v[6], options);
    else
      break;
  }
  double sum = 0.0;
  for (const Observation& ob : obs) sum += ((model(ob, v) - ob.value) / (ob.value.max(0.0) + 1e-12)).square().sum();
  fit.rms_residual = std::sqrt(sum / (3.0 * double(obs.size())));
  fit.brdf = CookTorrance::from_values(std::span<const double>(v, 8));
  if (!fit.converged) fit.flags.push_back("not-converged");
  return fit;
}

}  // namespace biscale::reconstruct

namespace biscale::reconstruct {

namespace {

// The scan: Schlick's f0 of dielectrics (about 0.04) to metals (near 1).
constexpr double kF0Low = 0.02, kF0High = 1.0, kF0Tolerance = 1e-3;
constexpr int kF0Scan = 13;
const double kGolden = 0.5 * (std::sqrt(5.0) - 1.0);

}  // namespace

int shared_f0_evaluations() {
  // Golden-section steps from an interior bracket (two scan intervals) to the
  // tolerance, plus its first two points; a bracket at an end is narrower and
  // takes no more.
  int steps = 0;
  for (double width = 2.0 * (kF0High - kF0Low) / (kF0Scan - 1); width > kF0Tolerance; width *= kGolden) ++steps;
  return kF0Scan + 2 + steps;
}

SharedF0 fit_shared_f0(const capture::Rig& rig, std::span<const TileTraces> tiles, const FitOptions& options,
                       const ProgressCallback& progress) {
  options.validate();
  SharedF0 out;
  out.tiles = int(tiles.size());
  std::vector<double> costs(tiles.size());
  const auto total = [&](double f0) {
    FitOptions o = options;
    o.fixed_f0 = f0;
    tbb::parallel_for(std::size_t(0), tiles.size(), [&](std::size_t t) { costs[t] = fit_tile(rig, tiles[t], o).cost; });
    double sum = 0.0;
    for (double c : costs) sum += c;  // in tile order, whatever the threads
    out.profile.emplace_back(f0, sum);
    if (progress)
      progress(std::min(out.profile.size(), std::size_t(shared_f0_evaluations())),
               std::size_t(shared_f0_evaluations()));
    return sum;
  };
  std::vector<double> grid(kF0Scan), value(kF0Scan);
  for (int k = 0; k < kF0Scan; ++k) {
    grid[std::size_t(k)] = kF0Low + (kF0High - kF0Low) * k / (kF0Scan - 1);
    value[std::size_t(k)] = total(grid[std::size_t(k)]);
  }
  const int best = int(std::min_element(value.begin(), value.end()) - value.begin());
  double a = grid[std::size_t(std::max(best - 1, 0))], b = grid[std::size_t(std::min(best + 1, kF0Scan - 1))];
  const double r = kGolden;
  double x1 = b - r * (b - a), x2 = a + r * (b - a);
  double f1 = total(x1), f2 = total(x2);
  while (b - a > kF0Tolerance) {
    if (f1 <= f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - r * (b - a);
      f1 = total(x1);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + r * (b - a);
      f2 = total(x2);
    }
  }
  std::sort(out.profile.begin(), out.profile.end());
  const auto it = std::min_element(out.profile.begin(), out.profile.end(),
                                   [](const auto& p, const auto& q) { return p.second < q.second; });
  out.f0 = it->first;
  out.cost = it->second;
  out.low = out.high = out.f0;
  for (const auto& [f0, cost] : out.profile)
    if (cost <= 1.01 * out.cost) out.low = std::min(out.low, f0), out.high = std::max(out.high, f0);
  return out;
}

}  // namespace biscale::reconstruct

#include "biscale/mapping/brdf_mapping.hpp"

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "alternation.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "facet_terms.hpp"
#include "height_step.hpp"

namespace biscale::mapping {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

RowMatrix weights_matrix(const Eigen::VectorXd& stacked, Eigen::Index terms) {
  return Eigen::Map<const RowMatrix>(stacked.data(), stacked.size() / terms, terms);
}

// ---- Initialization: planar quads on a symmetric pyramid. Column i of the
// grid rises with slope tangent sigma_i, row j with sigma_j; sigma is
// (t_0, ..., t_{K-1}, [0,] -t_{K-1}, ..., -t_0), K = floor(N_h / 2), so
// h(a, b) = P(a) + P(b) with P the running sum, which closes periodically.
HeightField pyramid(const PatchGeometry& g, std::span<const double> slope_angles) {
  const int n = g.n_h, k = int(slope_angles.size());
  std::vector<double> sigma(std::size_t(n), 0.0);
  for (int i = 0; i < k; ++i) {
    sigma[std::size_t(i)] = std::tan(slope_angles[std::size_t(i)]);
    sigma[std::size_t(n - 1 - i)] = -sigma[std::size_t(i)];
  }
  std::vector<double> p(std::size_t(n + 1), 0.0);
  for (int i = 0; i < n; ++i) p[std::size_t(i + 1)] = p[std::size_t(i)] + g.pitch_mm * sigma[std::size_t(i)];
  std::vector<double> h;
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a) h.push_back(p[std::size_t(a)] + p[std::size_t(b)]);
  return {g, std::move(h)};
}

// The unshadowed model of a pyramid, all facets sharing one mixture whose
// weights are solved exactly: the shared weights and the squared error.
class PyramidFit final : public ceres::FirstOrderFunction {
 public:
  PyramidFit(const BrdfMappingOptions& options, const AngularDomain& domain, std::span<const CookTorrance> basis,
             const BrdfSamples& target)
      : options_(options),
        domain_(domain),
        basis_(basis),
        target_(target),
        vis_(FacetVisibility::unoccluded(HeightField::flat(options.geometry), domain)),
        sqrt_w_(detail::pair_weights(domain).cwiseSqrt()) {}

  int NumParameters() const override { return options_.geometry.n_h / 2; }

  struct Fit {
    Eigen::VectorXd weights;
    double loss = 0.0;
  };

  Fit fit(std::span<const double> angles) const {
    const HeightField field = pyramid(options_.geometry, angles);
    const Eigen::MatrixXd design = effective_brdf_design(field, vis_, domain_, basis_);
    const Eigen::Index terms = Eigen::Index(basis_.size());
    Eigen::MatrixXd shared = Eigen::MatrixXd::Zero(design.rows(), terms);
    for (int f = 0; f < field.facet_count(); ++f) shared += design.middleCols(f * terms, terms);
    const Eigen::VectorXd row_w = sqrt_w_.replicate(1, 3).transpose().reshaped();
    const Eigen::MatrixXd a = row_w.asDiagonal() * shared;
    const Eigen::VectorXd y = row_w.cwiseProduct(Eigen::Map<const Eigen::VectorXd>(target_.data(), target_.size()));
    Fit out;
    out.weights = bounded_weights(a.transpose() * a, a.transpose() * y);
    out.loss = (a * out.weights - y).squaredNorm() / y.squaredNorm() + detail::limit_penalty(field, options_.limits);
    return out;
  }

  bool Evaluate(const double* x, double* cost, double* gradient) const override {
    const std::span<const double> angles(x, std::size_t(NumParameters()));
    *cost = fit(angles).loss;
    if (gradient == nullptr) return true;
    constexpr double kStep = 1e-5;  // rad
    for (int k = 0; k < NumParameters(); ++k) {
      std::vector<double> a(angles.begin(), angles.end()), b = a;
      a[std::size_t(k)] += kStep;
      b[std::size_t(k)] -= kStep;
      gradient[k] = (fit(a).loss - fit(b).loss) / (2.0 * kStep);
    }
    return true;
  }

 private:
  const BrdfMappingOptions& options_;
  const AngularDomain& domain_;
  std::span<const CookTorrance> basis_;
  const BrdfSamples& target_;
  FacetVisibility vis_;
  Eigen::VectorXd sqrt_w_;
};

// Non-increasing sequences of `k` levels (a convex pyramid: steeper at its base).
void convex_starts(int k, std::span<const double> levels, std::vector<double>& prefix,
                   std::vector<std::vector<double>>& out) {
  if (int(prefix.size()) == k) {
    out.push_back(prefix);
    return;
  }
  for (double l : levels)
    if (prefix.empty() || l <= prefix.back()) {
      prefix.push_back(l);
      convex_starts(k, levels, prefix, out);
      prefix.pop_back();
    }
}

void check_basis(std::span<const CookTorrance> basis) {
  if (basis.empty()) throw Error("BRDF mapping: the ink basis is empty");
}

}  // namespace

std::string to_string(MappingStop stop) {
  switch (stop) {
    case MappingStop::converged:
      return "converged";
    case MappingStop::max_rounds:
      return "max_rounds";
    case MappingStop::no_progress:
      return "no_progress";
  }
  return "unknown";
}

void BrdfMappingOptions::validate() const {
  HeightField::flat(geometry);  // checks N_h and the pitch
  if (geometry.n_h < 2) throw Error("BRDF mapping: N_h must be at least 2 (one periodic cell is flat)");
  if (!(limits.max_height_range_mm > 0.0)) throw Error("BRDF mapping: the maximum height range must be positive (mm)");
  if (!(limits.max_slope_rad > 0.0 && limits.max_slope_rad < 0.5 * kPi))
    throw Error("BRDF mapping: the maximum facet slope must lie between 0 and 90 degrees");
  init_grid.validate("BRDF mapping: init grid");
  error_grid.validate("BRDF mapping: error grid");
  for (int s : {fit_subdivisions, error_subdivisions})
    if (s < 1 || s > 64) throw Error("BRDF mapping: visibility subdivisions must be 1 to 64, not " + std::to_string(s));
  if (!(min_reduction >= 0.0 && min_reduction < 1.0))
    throw Error("BRDF mapping: the minimum error reduction must be in [0, 1)");
  if (max_rounds < 1 || frame_rounds < 1) throw Error("BRDF mapping: at least one round is needed");
  if (patience < 1 || frame_patience < 1)
    throw Error("BRDF mapping: the patience must be at least one stalled round, not " +
                std::to_string(std::min(patience, frame_patience)));
  if (diagonal_passes < 0 || frame_diagonal_passes < 0)
    throw Error("BRDF mapping: the diagonal passes must be 0 or more, not " +
                std::to_string(std::min(diagonal_passes, frame_diagonal_passes)));
  if (frame_starts < 1)
    throw Error("BRDF mapping: a turned start needs at least one alternation, not " + std::to_string(frame_starts));
  if (!(frame_restart_ratio >= 1.0))
    throw Error(
        "BRDF mapping: the restart ratio of a turned start must be at least 1 (its error against the "
        "unrotated patch's), not " +
        std::to_string(frame_restart_ratio));
  if (height_iterations < 1) throw Error("BRDF mapping: at least one height iteration is needed");
  if (!(weights_tolerance > 0.0 && weights_tolerance <= 1e-3))
    throw Error("BRDF mapping: the weights tolerance must be in (0, 1e-3], not " + std::to_string(weights_tolerance));
  if (step_phi < 1 || step_phi > error_grid.n_phi)
    throw Error("BRDF mapping: step directions per theta row must be 1 to the error grid's " +
                std::to_string(error_grid.n_phi) + ", not " + std::to_string(step_phi));
}

MappingDomains::MappingDomains(const BrdfMappingOptions& options)
    : init(AngularDomain::from_grid(options.init_grid)), error(AngularDomain::from_grid(options.error_grid)) {}

BrdfSamples patch_brdf(const BiscalePatch& patch, std::span<const CookTorrance> basis, const AngularDomain& domain,
                       int subdivisions) {
  const FacetVisibility vis(patch.field, domain, {subdivisions});
  return effective_brdf(patch.field, vis, domain, basis, patch.weights);
}

double patch_error(const BiscalePatch& patch, std::span<const CookTorrance> basis, const BrdfSamples& target,
                   const AngularDomain& domain, int subdivisions) {
  return relative_brdf_error(target, patch_brdf(patch, basis, domain, subdivisions), domain);
}

BiscalePatch initial_patch(const MappingTarget& target, std::span<const CookTorrance> basis,
                           const BrdfMappingOptions& options, const MappingDomains& domains) {
  options.validate();
  check_basis(basis);
  const int k = options.geometry.n_h / 2;
  auto* fit = new PyramidFit(options, domains.init, basis, target.init);
  ceres::GradientProblem problem(fit);  // owns `fit`
  std::vector<double> best(std::size_t(k), 0.0);
  if (k > 0) {
    // No zero level: without shadowing the loss is even in every slope, so
    // a flat start is a stationary point that L-BFGS, and then the
    // alternation (flat is a saddle of it too), would never leave.
    std::vector<double> levels;
    for (double deg : {5.0, 15.0, 30.0, 45.0, 60.0})
      if (deg * kPi / 180 <= options.limits.max_slope_rad) levels.push_back(deg * kPi / 180);
    std::vector<std::vector<double>> starts;
    std::vector<double> prefix;
    convex_starts(k, levels, prefix, starts);
    double best_loss = std::numeric_limits<double>::infinity();
    for (const auto& s : starts)
      if (const double l = fit->fit(s).loss; l < best_loss) {
        best_loss = l;
        best = s;
      }
    ceres::GradientProblemSolver::Summary summary;
    ceres::Solve(detail::lbfgs_options(30), problem, best.data(), &summary);
    // Without shadowing only the slopes' magnitudes matter; order them into
    // a convex pyramid.
    for (double& a : best) a = std::abs(a);
    std::sort(best.begin(), best.end(), std::greater<>());
  }
  const Eigen::VectorXd shared = fit->fit(best).weights;
  BiscalePatch patch{detail::within_limits(pyramid(options.geometry, best), options.limits), {}};
  patch.weights = shared.transpose().replicate(patch.field.facet_count(), 1);
  return patch;
}

BrdfMappingResult detail::alternate(BiscalePatch start, const MappingTarget& target,
                                    std::span<const CookTorrance> basis, const BrdfMappingOptions& options,
                                    const MappingDomains& domains) {
  options.validate();
  check_basis(basis);
  const Eigen::Index terms = Eigen::Index(basis.size());
  if (start.field.n() != options.geometry.n_h || start.weights.rows() != start.field.facet_count() ||
      start.weights.cols() != terms)
    throw Error("BRDF mapping: the start patch does not match the options' geometry and the basis");
  const VisibilityOptions vis_options{options.fit_subdivisions};
  // The exact error (visibility recomputed for `field`) on `domain`.
  const auto exact_error = [&](const HeightField& field, const Eigen::MatrixXd& w, const AngularDomain& domain,
                               const BrdfSamples& samples) {
    const FacetVisibility vis(field, domain, vis_options);
    return relative_brdf_error(samples, effective_brdf(field, vis, domain, basis, w), domain);
  };
  // Steps draw their directions from the error grid by index.
  if (domains.error.incident.size() != std::size_t(options.error_grid.size()) ||
      domains.error.outgoing.size() != std::size_t(options.error_grid.size()))
    throw Error("BRDF mapping: the domains were built for another error grid than the options'");
  if (target.error.rows() != Eigen::Index(domains.error.pair_count()))
    throw Error("BRDF mapping: the target's error samples do not match the error domain");

  // A tilted start (shading-frame mapping) keeps its ramp: the tilt is the
  // frame's, and only the relief is fitted.
  if (!start.field.is_periodic())
    throw Error("BRDF mapping: the start patch does not tile (opposite edges must differ by one ramp)");
  const Ramp ramp = start.field.ramp();
  HeightField field = detail::field_from(
      start.field, detail::free_heights_of(detail::within_limits(start.field, options.limits)), ramp);
  Eigen::MatrixXd weights = start.weights;
  // The weights step's normal equations on the whole error grid for the
  // current heights; they also give any weights' exact error there.
  const auto equations_for = [&](const HeightField& f) {
    return weight_normal_equations(f, FacetVisibility(f, domains.error, vis_options), domains.error, basis,
                                   target.error);
  };
  const auto error_of = [](const WeightNormalEquations& ne, const Eigen::MatrixXd& w) {
    return weights_error(ne, w.transpose().reshaped());
  };
  // The weights step: each facet its own weights, or one BRDF on all of them.
  const auto weights_step = [&](const WeightNormalEquations& ne) {
    if (!options.one_brdf) {
      IterativeWeightsOptions iterative;
      iterative.tolerance = options.weights_tolerance;
      iterative.start = weights.transpose().reshaped();
      return solve_facet_weights(ne, int(terms), iterative);
    }
    const FacetWeights shared = solve_facet_weights(shared_facet_equations(ne, int(terms)), int(terms));
    return FacetWeights{shared.weights.replicate(field.facet_count(), 1), shared.error};
  };
  WeightNormalEquations equations = equations_for(field);
  BrdfMappingResult result;
  result.seed = options.seed;
  result.patch = {field, weights};
  result.initial_error = error_of(equations, weights);
  double best = result.initial_error;
  const auto keep_if_best = [&](double e) {
    if (e < best) {
      best = e;
      result.patch = {field, weights};
    }
  };
  int stalled = 0;
  std::mt19937_64 rng(options.seed);
  // One diagonal pass from the best patch: each cell in turn split along its
  // other diagonal, and kept where the weights re-solved for it lower the
  // error on the whole error grid. A split that does not lower the error on
  // freshly drawn step directions, the weights re-solved there, is not tried
  // on the whole grid.
  const auto diagonal_pass = [&] {
    // `equations` are always those of `field`: rebuilt only when the best patch is another.
    if (field.heights() != result.patch.field.heights() || field.diagonals() != result.patch.field.diagonals()) {
      field = result.patch.field;
      equations = equations_for(field);
    }
    weights = result.patch.weights;
    const detail::StepDomain step =
        detail::draw_step_domain(options.error_grid, domains.error, target.error, options.step_phi, rng);
    const auto step_error = [&](const HeightField& f) {
      return weights_step(weight_normal_equations(f, FacetVisibility(f, step.domain, vis_options), step.domain,
                                                  basis, step.target))
          .error;
    };
    double field_step_error = step_error(field);
    for (std::size_t c = 0; c < field.diagonals().size(); ++c) {
      std::vector<Diagonal> diagonals = field.diagonals();
      diagonals[c] = diagonals[c] == Diagonal::rising ? Diagonal::falling : Diagonal::rising;
      HeightField flipped(field.geometry(), field.heights(), std::move(diagonals));
      if (!detail::cells_within_slope_limit(flipped, std::span(&c, 1), options.limits)) continue;
      const double flipped_step_error = step_error(flipped);
      if (!(flipped_step_error < field_step_error)) continue;
      WeightNormalEquations flipped_equations = equations_for(flipped);
      const FacetWeights fw = weights_step(flipped_equations);
      if (fw.error < best) {
        field = std::move(flipped);
        field_step_error = flipped_step_error;
        equations = std::move(flipped_equations);
        weights = weights_matrix(fw.weights, terms);
        keep_if_best(fw.error);
      }
    }
  };
  int passes_left = options.diagonal_passes;
  result.stop = MappingStop::max_rounds;
  for (int round = 1; round <= options.max_rounds; ++round) {
    result.rounds = round;
    const double before = best;
    const FacetWeights fw = weights_step(equations);
    weights = weights_matrix(fw.weights, terms);
    keep_if_best(fw.error);

    const detail::StepDomain step =
        detail::draw_step_domain(options.error_grid, domains.error, target.error, options.step_phi, rng);
    const FacetVisibility vis(field, step.domain, vis_options);
    const double step_start =
        relative_brdf_error(step.target, effective_brdf(field, vis, step.domain, basis, weights), step.domain);
    std::vector<double> x = detail::free_heights_of(field);
    detail::minimize_heights(
        new detail::HeightStep(field, ramp, options.limits, vis, step.domain, basis, weights, step.target),
        x, options.height_iterations);
    HeightField candidate = detail::within_limits(detail::field_from(field, x, ramp), options.limits);
    bool moved = false;
    for (int attempt = 0; attempt < 3; ++attempt) {
      if (exact_error(candidate, weights, step.domain, step.target) < step_start) {
        field = candidate;
        moved = true;
        break;
      }
      // The exact error (visibility recomputed) rejects the step: halve it.
      std::vector<double> half(field.heights().size());
      for (std::size_t v = 0; v < half.size(); ++v) half[v] = 0.5 * (field.heights()[v] + candidate.heights()[v]);
      candidate = field.with_heights(std::move(half));
    }
    // Heights that did not move keep their equations.
    if (moved) equations = equations_for(field);
    const double e = error_of(equations, weights);
    keep_if_best(e);
    result.round_errors.push_back(e);
    if (options.on_round) options.on_round(round, options.max_rounds);
    stalled = best < before * (1.0 - options.min_reduction) ? 0 : stalled + 1;
    if (stalled == options.patience || round == options.max_rounds) {
      // A pass that gains as a round must lets the rounds go on.
      if (passes_left > 0) {
        --passes_left;
        const double before_pass = best;
        diagonal_pass();
        if (best < before_pass * (1.0 - options.min_reduction)) {
          stalled = 0;
          continue;
        }
      }
      if (stalled == options.patience)
        result.stop = best < result.initial_error ? MappingStop::converged : MappingStop::no_progress;
      break;
    }
  }
  // The last heights' own weights.
  const FacetWeights fw = weights_step(equations);
  weights = weights_matrix(fw.weights, terms);
  keep_if_best(fw.error);
  result.fit_error = best;
  result.error = std::numeric_limits<double>::quiet_NaN();
  return result;
}

BrdfMappingResult refine_patch(BiscalePatch start, const MappingTarget& target, std::span<const CookTorrance> basis,
                               const BrdfMappingOptions& options, const MappingDomains& domains) {
  BrdfMappingResult result = detail::alternate(std::move(start), target, basis, options, domains);
  result.error = patch_error(result.patch, basis, target.error, domains.error, options.error_subdivisions);
  return result;
}

BrdfMappingResult map_brdf(const MappingTarget& target, std::span<const CookTorrance> basis,
                           const BrdfMappingOptions& options, const MappingDomains& domains) {
  return refine_patch(initial_patch(target, basis, options, domains), target, basis, options, domains);
}

}  // namespace biscale::mapping

#include "biscale/mapping/ink_assignment.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"
#include "biscale/mapping/effective_brdf.hpp"

namespace biscale::mapping {

void PrintableOptions::validate() const {
  if (candidates < 1 || candidates > 256)
    throw Error("printable weights: candidates must be 1 to 256, not " + std::to_string(candidates));
  if (max_sweeps < 0 || max_sweeps > 1000)
    throw Error("printable weights: max_sweeps must be 0 to 1000, not " + std::to_string(max_sweeps));
  if (!(tolerance >= 0.0 && tolerance < 1.0))
    throw Error("printable weights: tolerance must be at least 0 and below 1, not " + std::to_string(tolerance));
}

PrintableWeights one_ink_weights(const WeightNormalEquations& equations, const gamut::Gamut& gamut) {
  const int terms = int(gamut.data().basis.size());
  const WeightNormalEquations shared = shared_facet_equations(equations, terms);
  const Eigen::MatrixXd& table = gamut.lookup_weights();  // entries x terms
  // Each entry's w' G w - 2 w' r, all at once.
  const Eigen::VectorXd cost = ((table * shared.gram).cwiseProduct(table)).rowwise().sum() - 2.0 * (table * shared.rhs);
  Eigen::Index best = 0;
  cost.minCoeff(&best);  // the first of equal minima: deterministic
  const Eigen::VectorXd w = table.row(best).transpose();
  gamut::InkMatch match{int(best), gamut.lookup_inks()[std::size_t(best)], w, 0.0};
  PrintableWeights out;
  out.weights = w.replicate(equations.rhs.size() / terms, 1);
  out.facets.assign(std::size_t(equations.rhs.size() / terms), match);
  out.error = weights_error(equations, out.weights);
  return out;
}

PrintableWeights printable_weights(const WeightNormalEquations& equations, const Eigen::VectorXd& mapped,
                                   const gamut::Gamut& gamut, const PrintableOptions& options,
                                   std::span<const int> start) {
  options.validate();
  const Eigen::Index terms = Eigen::Index(gamut.data().basis.size()), n = equations.rhs.size();
  if (mapped.size() != n || n % terms != 0 || equations.gram.rows() != n)
    throw Error("printable weights: " + std::to_string(mapped.size()) + " mapped weights and normal equations of " +
                std::to_string(n) + " do not hold whole facets of the gamut's " + std::to_string(terms) + " terms");
  const Eigen::Index facets = n / terms;
  const Eigen::MatrixXd& metric = gamut.gram();
  const Eigen::MatrixXd& table = gamut.lookup_weights();
  // Facet f's ink, its error against the facet's mapped weights in the basis metric.
  const auto match = [&](int entry, Eigen::Index f) {
    const Eigen::VectorXd ink = table.row(entry).transpose(), want = mapped.segment(f * terms, terms), d = ink - want;
    const double norm = want.dot(metric * want), diff = d.dot(metric * d);
    return gamut::InkMatch{entry, gamut.lookup_inks()[std::size_t(entry)], ink,
                           norm > 0.0 ? std::sqrt(std::max(0.0, diff) / norm) : (diff > 0.0 ? 1.0 : 0.0)};
  };
  const auto weights_of = [&](std::span<const int> entries) {
    Eigen::VectorXd w(n);
    for (Eigen::Index f = 0; f < facets; ++f)
      w.segment(f * terms, terms) = table.row(entries[std::size_t(f)]).transpose();
    return w;
  };
  // q(w) = w' G w / 2 - r' w: the squared error up to a scale and a constant.
  const auto objective = [&](const Eigen::VectorXd& w) {
    return 0.5 * w.dot(equations.gram * w) - equations.rhs.dot(w);
  };
  std::vector<int> entry;
  for (Eigen::Index f = 0; f < facets; ++f)
    entry.push_back(gamut.lookup().nearest_entries(mapped.segment(f * terms, terms), 1).front());
  PrintableWeights out;
  out.weights = weights_of(entry);
  if (!start.empty()) {
    if (Eigen::Index(start.size()) != facets)
      throw Error("printable weights: " + std::to_string(start.size()) + " starting inks for " +
                  std::to_string(facets) + " facets");
    for (int e : start)
      if (e < 0 || std::size_t(e) >= gamut.lookup().size())
        throw Error("printable weights: starting ink entry " + std::to_string(e) + " is not in the gamut's table of " +
                    std::to_string(gamut.lookup().size()));
    if (Eigen::VectorXd w = weights_of(start); objective(w) < objective(out.weights)) {
      out.weights = std::move(w);
      entry.assign(start.begin(), start.end());
    }
  }
  // Coordinate descent on q over each facet's inks from `w` (the facets'
  // `entries`); g is q's gradient, kept up to date, and the error follows
  // from q (weights_error's residual is 2 q + norm2).
  const auto error_of = [&](double q) {
    return equations.norm2 > 0.0 ? std::sqrt(std::max(0.0, 2.0 * q + equations.norm2) / equations.norm2) : 0.0;
  };
  const auto descend = [&](Eigen::VectorXd& w, std::vector<int>& entries) {
    Eigen::VectorXd g = equations.gram * w - equations.rhs;
    double q = objective(w);
    for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
      bool changed = false;
      const double q_before = q;
      for (Eigen::Index f = 0; f < facets; ++f) {
        const auto block = equations.gram.block(f * terms, f * terms, terms, terms);
        const Eigen::VectorXd wf = w.segment(f * terms, terms);
        const Eigen::VectorXd gf = g.segment(f * terms, terms);
        // The facet's best weights with the others fixed (exact: few variables).
        const Eigen::VectorXd best = bounded_weights(block, block * wf - gf);
        double best_change = -1e-15 * std::max(1.0, equations.norm2);
        int pick = -1;
        for (int e : gamut.lookup().nearest_entries(best, options.candidates)) {
          const Eigen::VectorXd d = table.row(e).transpose() - wf;
          if (const double change = d.dot(gf) + 0.5 * d.dot(block * d); change < best_change) {
            best_change = change;
            pick = e;
          }
        }
        if (pick < 0) continue;
        q += best_change;
        g.noalias() += equations.gram.middleCols(f * terms, terms) * (table.row(pick).transpose() - wf);
        w.segment(f * terms, terms) = table.row(pick).transpose();
        entries[std::size_t(f)] = pick;
        changed = true;
      }
      if (!changed || error_of(q_before) - error_of(q) < options.tolerance) break;
    }
    return q;
  };
  const double q = descend(out.weights, entry);
  // A target that no ink's facets can approach (darker or duller than every
  // ink, say) has best weights whose nearest inks are far off, and the
  // descent from them can end above one ink on every facet: then it also
  // descends from that one ink and keeps the lower. Lookup entries are valid
  // weights (w >= 0, sum <= 1), so no one ink beats the best valid weights
  // shared by all facets: only where those beat the descent (with a margin
  // for rounding) is the table searched.
  const WeightNormalEquations shared = shared_facet_equations(equations, int(terms));
  if (facets > 0 && weights_error(shared, bounded_weights(shared.gram, shared.rhs)) < error_of(q) + 1e-6) {
    const PrintableWeights one = one_ink_weights(equations, gamut);
    if (one.error < error_of(q)) {
      Eigen::VectorXd w = one.weights;
      std::vector<int> entries(std::size_t(facets), one.facets.front().entry);
      if (descend(w, entries) < q) {
        out.weights = std::move(w);
        entry = std::move(entries);
      }
    }
  }
  for (Eigen::Index f = 0; f < facets; ++f) out.facets.push_back(match(entry[std::size_t(f)], f));
  out.error = weights_error(equations, out.weights);
  return out;
}

InkAssignment assign_inks(const BiscalePatch& patch, const gamut::Gamut& gamut, const BrdfSamples& target,
                          const AngularDomain& domain, int subdivisions) {
  const auto& basis = gamut.data().basis;
  const FacetVisibility vis(patch.field, domain, {subdivisions});
  const WeightNormalEquations equations = weight_normal_equations(patch.field, vis, domain, basis, target);
  const Eigen::VectorXd mapped = patch.weights.transpose().reshaped();
  PrintableWeights p = printable_weights(equations, mapped, gamut);
  InkAssignment out{patch, std::move(p.facets), weights_error(equations, mapped), p.error};
  out.printed.weights = p.weights.reshaped(patch.weights.cols(), patch.weights.rows()).transpose();
  return out;
}

std::vector<ImageF> render_patch_slices(const HeightField& field, std::span<const CookTorrance> basis,
                                        std::span<const Eigen::MatrixXd> weight_sets, const Vec3& wo, int size,
                                        int subdivisions) {
  if (size < 2 || size > 8192) throw Error("slice size " + std::to_string(size) + " must be in 2..8192");
  AngularDomain domain;
  std::vector<std::pair<int, int>> pixels;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      if (const auto wi = slice_direction(x, y, size)) {
        domain.incident.directions.push_back(*wi);
        domain.incident.weights.push_back(1.0);
        pixels.emplace_back(x, y);
      }
  domain.outgoing.directions = {wo.normalized()};
  domain.outgoing.weights = {1.0};
  const FacetVisibility vis(field, domain, {subdivisions});
  std::vector<ImageF> images;
  for (const Eigen::MatrixXd& weights : weight_sets) {
    const BrdfSamples s = effective_brdf(field, vis, domain, basis, weights);
    ImageF& image = images.emplace_back(size, size, 3);
    for (std::size_t k = 0; k < pixels.size(); ++k)
      for (int c = 0; c < 3; ++c) image.at(pixels[k].first, pixels[k].second, c) = float(s(Eigen::Index(k), c));
  }
  return images;
}

}  // namespace biscale::mapping

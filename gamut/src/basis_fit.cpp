#include "biscale/gamut/basis_fit.hpp"

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numeric>
#include <random>

#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"

namespace biscale::gamut {
namespace {

constexpr int kParams = 8;  // kd (3), ks (3), alpha, f0: CookTorrance::cook_torrance's order

// The measured BRDFs as one matrix, rows 3 p + channel, and the quadrature.
struct Tabulation {
  Eigen::MatrixXd y;          // rows x combinations
  Eigen::VectorXd d;          // per row: the pair's quadrature weight
  Eigen::VectorXd inv_norm2;  // per combination: 1 / ||y_c||^2, so that sums of E^2 come out
};

Tabulation tabulate(const std::vector<BrdfSamples>& measured, const AngularDomain& domain) {
  const Eigen::Index rows = 3 * Eigen::Index(domain.pair_count());
  Tabulation t;
  t.y.resize(rows, Eigen::Index(measured.size()));
  t.d.resize(rows);
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i)
      t.d.segment<3>(3 * Eigen::Index(domain.pair_index(i, o))).setConstant(domain.pair_weight(i, o));
  t.inv_norm2.resize(Eigen::Index(measured.size()));
  for (std::size_t c = 0; c < measured.size(); ++c) {
    if (std::size_t(measured[c].rows()) != domain.pair_count())
      throw Error("basis fit: combination " + std::to_string(c) + " has " + std::to_string(measured[c].rows()) +
                  " samples, the fitting domain " + std::to_string(domain.pair_count()));
    t.y.col(Eigen::Index(c)) = Eigen::Map<const Eigen::VectorXd>(measured[c].data(), rows);
    const double n2 = t.y.col(Eigen::Index(c)).cwiseAbs2().dot(t.d);
    if (!(n2 > 0.0)) throw Error("basis fit: combination " + std::to_string(c) + " is black (zero BRDF)");
    t.inv_norm2[Eigen::Index(c)] = 1.0 / n2;
  }
  return t;
}

// The weights step: every combination's bounded weights for basis b; returns
// sum_c E_c^2 (from the normal equations, without forming b w). The
// right-hand sides come a block of combinations at a time, one matrix
// product each.
double solve_weights(const Tabulation& t, const Eigen::MatrixXd& b, const std::vector<Eigen::Index>& cols,
                     Eigen::MatrixXd& w) {
  const Eigen::MatrixXd bd = b.transpose() * t.d.asDiagonal();
  const Eigen::MatrixXd gram = bd * b;
  constexpr std::size_t kBlock = 64;
  std::vector<double> err(cols.size());
  tbb::parallel_for(std::size_t(0), (cols.size() + kBlock - 1) / kBlock, [&](std::size_t block) {
    const std::size_t first = block * kBlock, n = std::min(kBlock, cols.size() - first);
    Eigen::MatrixXd y(t.y.rows(), Eigen::Index(n));
    for (std::size_t k = 0; k < n; ++k) y.col(Eigen::Index(k)) = t.y.col(cols[first + k]);
    const Eigen::MatrixXd rhs = bd * y;
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Index c = cols[first + k];
      const Eigen::VectorXd x = bounded_weights(gram, rhs.col(Eigen::Index(k)));
      w.col(Eigen::Index(first + k)) = x;
      // ||y||^2 - 2 x' B'Dy + x' G x, relative to ||y||^2.
      const double r2 = 1.0 / t.inv_norm2[c] - 2.0 * x.dot(rhs.col(Eigen::Index(k))) + x.dot(gram * x);
      err[first + k] = std::max(r2 * t.inv_norm2[c], 0.0);
    }
  });
  return std::accumulate(err.begin(), err.end(), 0.0);
}

// The basis step of ACLS: every row of the tabulated basis by NNLS, with the
// combinations weighted so that each one's relative error counts alike.
void solve_basis(const Tabulation& t, const Eigen::MatrixXd& w, const std::vector<Eigen::Index>& cols,
                 Eigen::MatrixXd& b) {
  Eigen::VectorXd s(Eigen::Index(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) s[Eigen::Index(k)] = t.inv_norm2[cols[k]];
  const Eigen::MatrixXd ws = w * s.asDiagonal();
  const Eigen::MatrixXd gram = ws * w.transpose();
  Eigen::MatrixXd y(t.y.rows(), Eigen::Index(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) y.col(Eigen::Index(k)) = t.y.col(cols[k]);
  const Eigen::MatrixXd h = y * ws.transpose();
  tbb::parallel_for(Eigen::Index(0), b.rows(),
                    [&](Eigen::Index r) { b.row(r) = nnls(gram, h.row(r).transpose()).transpose(); });
}

struct AclsResult {
  Eigen::MatrixXd basis;  // tabulated
  double objective = 0.0;
};

// `iteration_done` is called after each of the `iterations` (those that an
// early stop skips, too), for progress.
template <typename Step>
AclsResult acls(const Tabulation& t, const std::vector<Eigen::Index>& cols, int terms, int iterations,
                std::uint64_t seed, Step&& iteration_done) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Index> pick = cols;
  std::shuffle(pick.begin(), pick.end(), rng);
  AclsResult r;
  r.basis.resize(t.y.rows(), terms);
  for (int m = 0; m < terms; ++m) r.basis.col(m) = t.y.col(pick[std::size_t(m)]);
  Eigen::MatrixXd w(terms, Eigen::Index(cols.size()));
  double previous = std::numeric_limits<double>::infinity();
  int it = 0;
  for (; it < iterations; ++it) {
    r.objective = solve_weights(t, r.basis, cols, w);
    if (previous - r.objective < 1e-6 * previous) break;
    previous = r.objective;
    solve_basis(t, w, cols, r.basis);
    iteration_done();
  }
  for (; it < iterations; ++it) iteration_done();
  return r;
}

// The successive projection algorithm (Gillis and Vavasis 2014): the
// combinations at the vertices of the data's hull, found one by one as the
// column of largest norm (in the metric) after projecting out those found so
// far. With sum w <= 1 the data lies in the hull of 0 and the basis, so when
// the chart holds (near-)pure basis BRDFs, these are they.
Eigen::MatrixXd successive_projection(const Tabulation& t, int terms) {
  Eigen::MatrixXd r = t.d.cwiseSqrt().asDiagonal() * t.y;
  Eigen::MatrixXd picked(t.y.rows(), terms);
  for (int m = 0; m < terms; ++m) {
    Eigen::Index best = 0;
    r.colwise().squaredNorm().maxCoeff(&best);
    picked.col(m) = t.y.col(best);
    const Eigen::VectorXd u = r.col(best).normalized();
    r -= u * (u.transpose() * r);
  }
  return picked;
}

// One tabulated basis column: f(p) = rho(wi, wo) cos(theta_i), residual
// sqrt(d) (model - value) per channel.
struct ColumnResidual {
  Vec3 wi, wo;
  Rgb value;
  double sqrt_d;
  template <typename T>
  bool operator()(const T* const v, T* r) const {
    const Eigen::Array<T, 3, 1> f = CookTorrance::cook_torrance(v, wi, wo) * wi.z();
    for (int c = 0; c < 3; ++c) r[c] = (f[c] - value[c]) * sqrt_d;
    return true;
  }
};

// The range of value k of a term (CookTorrance::info() names kd, ks, alpha, f0).
const ParamInfo& param_info(int k) {
  const auto& p = CookTorrance::info().params;
  return k < 3 ? p[0] : k < 6 ? p[1] : k == 6 ? p[2] : p[3];
}

void set_bounds(ceres::Problem& problem, double* v) {
  for (int k = 0; k < kParams; ++k) {
    problem.SetParameterLowerBound(v, k, param_info(k).min);
    problem.SetParameterUpperBound(v, k, param_info(k).max);
  }
}

ceres::Solver::Options solver_options(int iterations) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = iterations;
  so.num_threads = 1;  // parallel across problems instead; keeps results thread-count independent
  so.logging_type = ceres::SILENT;
  return so;
}

// A Cook-Torrance fit of one tabulated column, from several roughness starts
// with kd and ks solved linearly for each.
CookTorrance fit_column(const Eigen::VectorXd& column, const AngularDomain& domain) {
  const std::size_t ni = domain.incident.size(), pairs = domain.pair_count();
  std::vector<ColumnResidual> res;
  res.reserve(pairs);
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i) {
      const Eigen::Index p = Eigen::Index(domain.pair_index(i, o));
      res.push_back({domain.incident.directions[i], domain.outgoing.directions[o], column.segment<3>(3 * p),
                     std::sqrt(domain.pair_weight(i, o))});
    }
  double best_cost = std::numeric_limits<double>::infinity();
  std::array<double, kParams> best{};
  for (double alpha : {0.03, 0.08, 0.2, 0.5}) {
    std::array<double, kParams> v = {0, 0, 0, 0, 0, 0, alpha, 0.9};
    // kd and ks enter linearly: per channel, a 2-term NNLS.
    const double unit_d[kParams] = {1, 1, 1, 0, 0, 0, alpha, 0.9}, unit_s[kParams] = {0, 0, 0, 1, 1, 1, alpha, 0.9};
    for (int c = 0; c < 3; ++c) {
      Eigen::Matrix2d g = Eigen::Matrix2d::Zero();
      Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
      for (const ColumnResidual& r : res) {
        const Eigen::Vector2d a(CookTorrance::cook_torrance(unit_d, r.wi, r.wo)[c] * r.wi.z() * r.sqrt_d,
                                CookTorrance::cook_torrance(unit_s, r.wi, r.wo)[c] * r.wi.z() * r.sqrt_d);
        g += a * a.transpose();
        rhs += a * r.value[c] * r.sqrt_d;
      }
      const Eigen::VectorXd x = nnls(g, rhs);
      v[std::size_t(c)] = std::min(x[0], 1.0);
      v[std::size_t(3 + c)] = std::min(x[1], 1.0);
    }
    ceres::Problem problem;
    for (const ColumnResidual& r : res)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ColumnResidual, 3, kParams>(new ColumnResidual(r)),
                               nullptr, v.data());
    set_bounds(problem, v.data());
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options(100), &problem, &summary);
    if (summary.final_cost < best_cost) {
      best_cost = summary.final_cost;
      best = v;
    }
  }
  return CookTorrance::from_values(best);
}

// The joint basis step with weights fixed: sum_c E_c^2 is, up to a constant,
// F = sum over tabulated rows r of d_r (b_r' G b_r - 2 b_r' h_r), where b_r
// holds the N basis values at the row's pair and channel, G = sum_c s_c w_c
// w_c' and h_r = sum_c s_c y_rc w_c. Term m's value depends on its own 8
// parameters only, so F's gradient and Gauss-Newton matrix come per pair
// from 8 x 8 blocks, G_mm' sum_ch d_r db_m db_m'^T: the structure that a
// generic least-squares solver's dense Jacobian (3N x 8N per pair, after a
// factorization of G) cannot see. Levenberg-Marquardt on it; parameters at a
// bound that the gradient pushes outward are held, and each step is
// projected into the bounds.
class JointBasisObjective {
 public:
  JointBasisObjective(const Tabulation& t, const Eigen::MatrixXd& w, const AngularDomain& domain) : terms_(w.rows()) {
    const Eigen::MatrixXd ws = w * t.inv_norm2.asDiagonal();
    gram_ = ws * w.transpose();
    h_ = (t.y * ws.transpose()).transpose();  // N x rows
    const std::size_t ni = domain.incident.size();
    for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
      for (std::size_t i = 0; i < ni; ++i)
        pairs_.push_back({domain.incident.directions[i], domain.outgoing.directions[o],
                          Eigen::Index(domain.pair_index(i, o)), domain.pair_weight(i, o)});
  }

  Eigen::Index size() const { return kParams * terms_; }

  // F at parameters v (terms x 8, row-major), with its gradient and
  // Gauss-Newton matrix when asked. Pairs are summed in fixed chunks, in
  // order, so the result does not depend on the thread count.
  double evaluate(const Eigen::VectorXd& v, Eigen::VectorXd* gradient, Eigen::MatrixXd* hessian) const {
    constexpr std::size_t kChunk = 64;
    const std::size_t chunks = (pairs_.size() + kChunk - 1) / kChunk;
    const Eigen::Index n = terms_, np = size();
    struct Part {
      double f = 0.0;
      Eigen::VectorXd g;
      Eigen::MatrixXd h;
    };
    std::vector<Part> parts(chunks);
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t k) {
      using Jet = ceres::Jet<double, kParams>;
      Part& part = parts[k];
      if (gradient) part.g = Eigen::VectorXd::Zero(np);
      if (hessian) part.h = Eigen::MatrixXd::Zero(np, np);
      Eigen::MatrixXd f(n, 3);
      std::vector<Eigen::Matrix<double, kParams, 3>> df(static_cast<std::size_t>(n));
      for (std::size_t q = k * kChunk; q < std::min(pairs_.size(), (k + 1) * kChunk); ++q) {
        const Pair& p = pairs_[q];
        for (Eigen::Index m = 0; m < n; ++m) {
          if (gradient || hessian) {
            Jet x[kParams];
            for (int j = 0; j < kParams; ++j) x[j] = Jet(v[m * kParams + j], j);
            const Eigen::Array<Jet, 3, 1> y = CookTorrance::cook_torrance(x, p.wi, p.wo);
            for (int c = 0; c < 3; ++c) {
              f(m, c) = y[c].a * p.wi.z();
              df[std::size_t(m)].col(c) = y[c].v * p.wi.z();
            }
          } else {
            f.row(m) =
                (CookTorrance::cook_torrance(v.data() + m * kParams, p.wi, p.wo) * p.wi.z()).matrix().transpose();
          }
        }
        const Eigen::MatrixXd hp = h_.middleCols(3 * p.index, 3);  // N x 3
        const Eigen::MatrixXd gf = gram_ * f;
        part.f += p.weight * (f.cwiseProduct(gf - 2.0 * hp)).sum();
        if (gradient) {
          const Eigen::MatrixXd q2 = 2.0 * p.weight * (gf - hp);  // dF/db per term and channel
          for (Eigen::Index m = 0; m < n; ++m)
            part.g.segment<kParams>(m * kParams) += df[std::size_t(m)] * q2.row(m).transpose();
        }
        if (hessian)
          for (Eigen::Index m = 0; m < n; ++m)
            for (Eigen::Index l = m; l < n; ++l)
              part.h.block<kParams, kParams>(m * kParams, l * kParams) +=
                  (2.0 * p.weight * gram_(m, l)) * df[std::size_t(m)] * df[std::size_t(l)].transpose();
      }
    });
    double total = 0.0;
    if (gradient) *gradient = Eigen::VectorXd::Zero(np);
    if (hessian) *hessian = Eigen::MatrixXd::Zero(np, np);
    for (const Part& part : parts) {
      total += part.f;
      if (gradient) *gradient += part.g;
      if (hessian) *hessian += part.h;
    }
    if (hessian) {
      Eigen::MatrixXd full = hessian->selfadjointView<Eigen::Upper>();
      *hessian = std::move(full);
    }
    return total;
  }

 private:
  struct Pair {
    Vec3 wi, wo;
    Eigen::Index index;
    double weight;
  };
  Eigen::Index terms_;
  Eigen::MatrixXd gram_, h_;
  std::vector<Pair> pairs_;
};

void refine_basis_jointly(const Tabulation& t, const Eigen::MatrixXd& w, const AngularDomain& domain,
                          std::vector<CookTorrance>& basis, int iterations) {
  const JointBasisObjective objective(t, w, domain);
  const Eigen::Index np = objective.size();
  Eigen::VectorXd v(np), lo(np), hi(np);
  for (std::size_t m = 0; m < basis.size(); ++m) {
    basis[m].to_values(std::span<double>(&v[Eigen::Index(m) * kParams], kParams));
    for (int k = 0; k < kParams; ++k) {
      lo[Eigen::Index(m) * kParams + k] = param_info(k).min;
      hi[Eigen::Index(m) * kParams + k] = param_info(k).max;
    }
  }
  Eigen::VectorXd g;
  Eigen::MatrixXd h;
  double f = objective.evaluate(v, &g, &h);
  double lambda = 1e-4;
  for (int it = 0; it < iterations; ++it) {
    // Held: at a bound, pushed outward.
    Eigen::MatrixXd a = h;
    Eigen::VectorXd rhs = -g;
    const double min_scale = 1e-12 * h.diagonal().maxCoeff() + 1e-300;  // parameters no combination uses
    for (Eigen::Index k = 0; k < np; ++k) {
      const double scale = std::max(h(k, k), min_scale);
      a(k, k) += lambda * scale;
      if ((v[k] <= lo[k] && g[k] > 0.0) || (v[k] >= hi[k] && g[k] < 0.0)) {
        a.row(k).setZero();
        a.col(k).setZero();
        a(k, k) = 1.0;
        rhs[k] = 0.0;
      }
    }
    const Eigen::VectorXd trial = (v + a.ldlt().solve(rhs)).cwiseMax(lo).cwiseMin(hi);
    const double trial_f = objective.evaluate(trial, nullptr, nullptr);
    if (trial_f < f) {
      v = trial;
      f = objective.evaluate(v, &g, &h);
      lambda = std::max(lambda / 3.0, 1e-12);
    } else {
      lambda *= 8.0;
    }
  }
  for (std::size_t m = 0; m < basis.size(); ++m)
    basis[m] = CookTorrance::from_values(std::span<const double>(&v[Eigen::Index(m) * kParams], kParams));
}

// A fit in progress: the basis, its weights (terms x combinations) and the
// objective sum_c E_c^2 of the weights step.
struct FitState {
  std::vector<CookTorrance> basis;
  Eigen::MatrixXd w;
  double objective = std::numeric_limits<double>::infinity();
  int refine_rounds = 0;
  std::string termination;
  int best_restart = 0;
  double acls_error = std::numeric_limits<double>::infinity();
};

// A start from scratch for `terms` basis BRDFs: the hull's vertices
// (successive projection), and ACLS from several random starts on an evenly
// spread subset (it only has to find the basin; the refinement sees every
// combination). Each start is converted to Cook-Torrance and the best kept.
template <typename Step>
FitState start_from_scratch(const Tabulation& t, const AngularDomain& domain, const std::vector<Eigen::Index>& all,
                            const BasisFitOptions& options, int terms, Step&& step) {
  // A seeded random subset: regular strides alias with the chart's grid.
  std::vector<Eigen::Index> subset = all;
  std::shuffle(subset.begin(), subset.end(), std::mt19937_64(options.seed));
  subset.resize(std::min(subset.size(), std::size_t(512)));
  std::sort(subset.begin(), subset.end());
  std::vector<Eigen::MatrixXd> starts(std::size_t(1 + options.restarts));
  starts[0] = successive_projection(t, terms);
  FitState s;
  // The random starts are independent (each seeded by its index), so they run
  // side by side; each of their iterations is a step.
  std::vector<double> objective(std::size_t(options.restarts));
  std::mutex progress;
  tbb::parallel_for(0, options.restarts, [&](int r) {
    AclsResult a = acls(t, subset, terms, options.acls_iterations, options.seed * 1000003u + std::uint64_t(r), [&] {
      const std::lock_guard<std::mutex> lock(progress);
      step();
    });
    objective[std::size_t(r)] = a.objective;
    starts[std::size_t(r + 1)] = std::move(a.basis);
  });
  for (double o : objective) s.acls_error = std::min(s.acls_error, std::sqrt(o / double(subset.size())));
  for (std::size_t k = 0; k < starts.size(); ++k) {
    std::vector<CookTorrance> basis(static_cast<std::size_t>(terms));
    tbb::parallel_for(0, terms, [&](int m) { basis[std::size_t(m)] = fit_column(starts[k].col(m), domain); });
    Eigen::MatrixXd wk(terms, Eigen::Index(all.size()));
    const double e = solve_weights(t, tabulate_basis(basis, domain), all, wk);
    if (e < s.objective) {
      s.objective = e;
      s.basis = std::move(basis);
      s.w = std::move(wk);
      s.best_restart = int(k);
    }
    step();
  }
  return s;
}

// Alternately the joint basis step and the weights step, keeping a round
// only when it lowers the error, until a round lowers it by under 0.1%.
template <typename Step>
void refine(const Tabulation& t, const AngularDomain& domain, const std::vector<Eigen::Index>& all, int rounds,
            FitState& s, Step&& step) {
  s.refine_rounds = 0;
  s.termination = "round limit";
  for (int round = 0; round < rounds; ++round) {
    std::vector<CookTorrance> trial = s.basis;
    refine_basis_jointly(t, s.w, domain, trial, 4);
    Eigen::MatrixXd trial_w(s.w.rows(), s.w.cols());
    const double next = solve_weights(t, tabulate_basis(trial, domain), all, trial_w);
    s.refine_rounds = round + 1;
    step();
    const double before = s.objective;
    if (next < s.objective) {
      s.basis = std::move(trial);
      s.w = std::move(trial_w);
      s.objective = next;
    }
    if (before - next < 1e-3 * before) {
      s.termination = "converged (error change below 0.1% in a round)";
      break;
    }
  }
}

// The fit's weights, every combination's error under the core metric and
// their summary.
BasisFit finished_fit(const std::vector<BrdfSamples>& measured, const AngularDomain& domain, const FitState& s) {
  BasisFit fit;
  fit.basis = s.basis;
  fit.weights = s.w.transpose();
  const Eigen::MatrixXd b = tabulate_basis(fit.basis, domain);
  const Eigen::Index count = s.w.cols();
  fit.errors.resize(std::size_t(count));
  tbb::parallel_for(Eigen::Index(0), count, [&](Eigen::Index c) {
    const Eigen::VectorXd mix = b * s.w.col(c);
    const BrdfSamples approx = Eigen::Map<const BrdfSamples>(mix.data(), mix.size() / 3, 3);
    fit.errors[std::size_t(c)] = relative_brdf_error(measured[std::size_t(c)], approx, domain);
  });
  std::vector<double> sorted = fit.errors;
  std::sort(sorted.begin(), sorted.end());
  BasisFitSummary& summary = fit.summary;
  summary.combinations = int(count);
  summary.refine_rounds = s.refine_rounds;
  summary.termination = s.termination;
  summary.mean_error = std::accumulate(sorted.begin(), sorted.end(), 0.0) / double(sorted.size());
  summary.p95_error = sorted[std::min(sorted.size() - 1, std::size_t(0.95 * double(sorted.size())))];
  summary.max_error = sorted.back();
  return fit;
}

}  // namespace

AngularDomain basis_fit_domain(const BasisFitOptions& options) {
  return AngularDomain::isotropic_reduction(options.grid);
}

Eigen::MatrixXd tabulate_basis(const std::vector<CookTorrance>& basis, const AngularDomain& domain) {
  Eigen::MatrixXd b(3 * Eigen::Index(domain.pair_count()), Eigen::Index(basis.size()));
  for (std::size_t m = 0; m < basis.size(); ++m) {
    const BrdfSamples s = sample_brdf(Brdf(basis[m]), domain);
    b.col(Eigen::Index(m)) = Eigen::Map<const Eigen::VectorXd>(s.data(), b.rows());
  }
  return b;
}

Eigen::MatrixXd basis_gram(const Eigen::MatrixXd& tabulated, const AngularDomain& domain) {
  Eigen::VectorXd d(tabulated.rows());
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i)
      d.segment<3>(3 * Eigen::Index(domain.pair_index(i, o))).setConstant(domain.pair_weight(i, o));
  return tabulated.transpose() * d.asDiagonal() * tabulated;
}

Eigen::VectorXd mixture_weights(const Eigen::MatrixXd& tabulated, const Eigen::MatrixXd& gram,
                                const BrdfSamples& samples, const AngularDomain& domain) {
  const Eigen::Index rows = tabulated.rows();
  const Eigen::Map<const Eigen::VectorXd> y(samples.data(), rows);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(tabulated.cols());
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i) {
      const Eigen::Index r = 3 * Eigen::Index(domain.pair_index(i, o));
      rhs += domain.pair_weight(i, o) * tabulated.middleRows<3>(r).transpose() * y.segment<3>(r);
    }
  return bounded_weights(gram, rhs);
}

void BasisFitOptions::validate() const {
  const auto check = [](const char* field, int value, int lo, int hi) {
    if (value < lo || value > hi)
      throw Error(std::string("basis fit options: ") + field + " must be " + std::to_string(lo) + " to " +
                  std::to_string(hi) + ", not " + std::to_string(value));
  };
  check("terms", terms, 1, 16);
  check("restarts", restarts, 0, 1000);
  check("acls_iterations", acls_iterations, 1, 100000);
  check("refine_rounds", refine_rounds, 0, 100000);
  if (size_rule) {
    check("size_rule.min_terms", size_rule->min_terms, 1, 16);
    check("size_rule.max_terms", size_rule->max_terms, size_rule->min_terms, 16);
    const auto check_fraction = [](const char* field, double value) {
      if (!(value >= 0.0 && value <= 1.0))
        throw Error(std::string("basis fit options: size_rule.") + field + " must be a relative error 0 to 1, not " +
                    std::to_string(value));
    };
    check_fraction("within", size_rule->within);
    check_fraction("enough", size_rule->enough);
  }
  grid.validate("basis fit options: grid");
}

BasisFit fit_brdf_basis(const std::vector<BrdfSamples>& measured, const BasisFitOptions& options) {
  options.validate();
  const int count = int(measured.size());
  std::optional<BasisSizeRule> rule = options.size_rule;
  std::string narrowed;
  if (rule) {
    if (count < 1) throw Error("basis fit: no combinations to fit");
    if (count < rule->max_terms) {
      rule->max_terms = count;
      rule->min_terms = std::min(rule->min_terms, count);
      narrowed = "range narrowed to " + std::to_string(rule->min_terms) + " to " + std::to_string(rule->max_terms) +
                 " terms (" + std::to_string(count) + " combinations); ";
    }
  } else if (count < options.terms) {
    throw Error("basis fit: " + std::to_string(count) + " combinations cannot determine " +
                std::to_string(options.terms) + " basis BRDFs");
  }
  const AngularDomain domain = basis_fit_domain(options);
  const Tabulation t = tabulate(measured, domain);
  std::vector<Eigen::Index> all(static_cast<std::size_t>(count));
  std::iota(all.begin(), all.end(), Eigen::Index(0));

  // Progress in steps: the first size's ACLS iterations, the conversion of
  // each of its starts and its rounds, then each later size's rounds; a size
  // that converges early jumps to its end.
  const int sizes = rule ? rule->max_terms - rule->min_terms + 1 : 1;
  const std::size_t first_steps = std::size_t(options.restarts) * std::size_t(options.acls_iterations) +
                                  std::size_t(1 + options.restarts + options.refine_rounds),
                    later_steps = std::size_t(options.refine_rounds),
                    total = first_steps + std::size_t(sizes - 1) * later_steps;
  std::size_t done = 0;
  const auto step = [&] {
    if (options.progress) options.progress(++done, total);
  };
  const auto jump = [&](std::size_t to) {
    done = to;
    if (options.progress) options.progress(done, total);
  };

  jump(0);  // the bar, from the start
  FitState s = start_from_scratch(t, domain, all, options, rule ? rule->min_terms : options.terms, step);
  refine(t, domain, all, options.refine_rounds, s, step);
  jump(first_steps);
  BasisFit fit = finished_fit(measured, domain, s);
  fit.summary.best_restart = s.best_restart;
  fit.summary.acls_error = s.acls_error;
  if (!rule) return fit;

  // Grow one term at a time; keep every size, choose once growth stops.
  std::vector<BasisFit> fits = {fit};
  while (int(s.basis.size()) < rule->max_terms && fits.back().summary.mean_error > rule->enough) {
    const std::vector<double>& errors = fits.back().errors;
    const auto worst = Eigen::Index(std::max_element(errors.begin(), errors.end()) - errors.begin());
    s.basis.push_back(fit_column(t.y.col(worst), domain));
    s.w.conservativeResize(Eigen::Index(s.basis.size()), Eigen::NoChange);
    s.objective = solve_weights(t, tabulate_basis(s.basis, domain), all, s.w);
    refine(t, domain, all, options.refine_rounds, s, step);
    jump(first_steps + std::size_t(fits.size()) * later_steps);
    fits.push_back(finished_fit(measured, domain, s));
  }
  std::vector<BasisSizePoint> curve;
  for (const BasisFit& f : fits)
    curve.push_back({int(f.basis.size()), f.summary.mean_error, f.summary.p95_error, f.summary.max_error,
                     std::sqrt(std::inner_product(f.errors.begin(), f.errors.end(), f.errors.begin(), 0.0) /
                               double(f.errors.size())),
                     f.summary.refine_rounds});
  // The first size within `enough` is the choice: a smaller one would have
  // to be within `within` of the range's largest, which growth stopped
  // short of. Without one, the range's largest is known.
  const BasisSizePoint& largest = curve.back();
  std::size_t chosen = curve.size() - 1;
  char why[256];
  if (largest.mean_error <= rule->enough) {
    std::snprintf(why, sizeof why, "N_m = %d, the first size with a mean error of at most %.2f%%", largest.terms,
                  100 * rule->enough);
  } else {
    chosen = 0;
    while (curve[chosen].mean_error > largest.mean_error + rule->within) ++chosen;
    std::snprintf(why, sizeof why,
                  "no size up to %d reached a mean error of %.2f%%; N_m = %d, the smallest within %.2f points of "
                  "the largest (mean %.2f%%)",
                  largest.terms, 100 * rule->enough, curve[chosen].terms, 100 * rule->within, 100 * largest.mean_error);
  }
  BasisFit result = std::move(fits[chosen]);
  result.summary.best_restart = s.best_restart;
  result.summary.acls_error = s.acls_error;
  result.summary.size_curve = std::move(curve);
  result.summary.size_choice = narrowed + why;
  return result;
}

}  // namespace biscale::gamut

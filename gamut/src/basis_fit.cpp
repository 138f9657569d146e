#include "biscale/gamut/basis_fit.hpp"

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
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
// sum_c E_c^2 (from the normal equations, without forming b w).
double solve_weights(const Tabulation& t, const Eigen::MatrixXd& b, const std::vector<Eigen::Index>& cols,
                     Eigen::MatrixXd& w) {
  const Eigen::MatrixXd bd = b.transpose() * t.d.asDiagonal();
  const Eigen::MatrixXd gram = bd * b;
  std::vector<double> err(cols.size());
  tbb::parallel_for(std::size_t(0), cols.size(), [&](std::size_t k) {
    const auto y = t.y.col(cols[k]);
    const Eigen::VectorXd rhs = bd * y;
    const Eigen::VectorXd x = bounded_weights(gram, rhs);
    w.col(Eigen::Index(k)) = x;
    const double r2 = y.cwiseAbs2().dot(t.d) - 2.0 * x.dot(rhs) + x.dot(gram * x);
    err[k] = std::max(r2, 0.0) * t.inv_norm2[cols[k]];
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

AclsResult acls(const Tabulation& t, const std::vector<Eigen::Index>& cols, int terms, int iterations,
                std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Index> pick = cols;
  std::shuffle(pick.begin(), pick.end(), rng);
  AclsResult r;
  r.basis.resize(t.y.rows(), terms);
  for (int m = 0; m < terms; ++m) r.basis.col(m) = t.y.col(pick[std::size_t(m)]);
  Eigen::MatrixXd w(terms, Eigen::Index(cols.size()));
  double previous = std::numeric_limits<double>::infinity();
  for (int it = 0; it < iterations; ++it) {
    r.objective = solve_weights(t, r.basis, cols, w);
    if (previous - r.objective < 1e-6 * previous) break;
    previous = r.objective;
    solve_basis(t, w, cols, r.basis);
  }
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

void set_bounds(ceres::Problem& problem, double* v) {
  const auto& p = CookTorrance::info().params;
  for (int k = 0; k < kParams; ++k) {
    const ParamInfo& info = k < 3 ? p[0] : k < 6 ? p[1] : k == 6 ? p[2] : p[3];
    problem.SetParameterLowerBound(v, k, info.min);
    problem.SetParameterUpperBound(v, k, info.max);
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

// The joint basis step with weights fixed: sum_c E_c^2 is, per tabulated row
// r, the quadratic b_r' G b_r - 2 b_r' h_r (G = sum_c s_c w_c w_c', h_r =
// sum_c s_c y_rc w_c) times the row's quadrature weight, i.e. the squared
// norm of sqrt(d_r) (L' b_r - L^-1 h_r) with G = L L'. One residual block per
// pair (3 channels x N terms) replaces one per combination and pair, with
// the same Gauss-Newton matrix. Each basis' values and their derivatives
// come from one dual-number evaluation; L' mixes them.
class JointCost : public ceres::CostFunction {
 public:
  JointCost(const Vec3& wi, const Vec3& wo, const Eigen::MatrixXd& lt, Eigen::MatrixXd u, double sqrt_d)
      : wi_(wi), wo_(wo), lt_(lt), u_(std::move(u)), sqrt_d_(sqrt_d) {
    for (Eigen::Index m = 0; m < lt.rows(); ++m) mutable_parameter_block_sizes()->push_back(kParams);
    set_num_residuals(int(3 * lt.rows()));
  }
  bool Evaluate(double const* const* v, double* r, double** jac) const override {
    using Jet = ceres::Jet<double, kParams>;
    const Eigen::Index n = lt_.rows();
    Eigen::MatrixXd f(3, n);                                                         // values
    std::vector<Eigen::Matrix<double, 3, kParams>> df(static_cast<std::size_t>(n));  // their derivatives
    for (Eigen::Index m = 0; m < n; ++m) {
      Jet x[kParams];
      for (int k = 0; k < kParams; ++k) x[k] = Jet(v[m][k], k);
      const Eigen::Array<Jet, 3, 1> y = CookTorrance::cook_torrance(x, wi_, wo_);
      for (int c = 0; c < 3; ++c) {
        f(c, m) = y[c].a * wi_.z();
        df[std::size_t(m)].row(c) = y[c].v.transpose() * wi_.z();
      }
    }
    for (int c = 0; c < 3; ++c)
      for (Eigen::Index a = 0; a < n; ++a) {
        double sum = -u_(a, c);
        for (Eigen::Index m = a; m < n; ++m) sum += lt_(a, m) * f(c, m);
        r[c * n + a] = sum * sqrt_d_;
      }
    if (jac)
      for (Eigen::Index m = 0; m < n; ++m) {
        if (!jac[m]) continue;
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, kParams, Eigen::RowMajor>> j(jac[m], 3 * n, kParams);
        for (int c = 0; c < 3; ++c)
          for (Eigen::Index a = 0; a < n; ++a)
            j.row(c * n + a) = (a <= m ? lt_(a, m) * sqrt_d_ : 0.0) * df[std::size_t(m)].row(c);
      }
    return true;
  }

 private:
  Vec3 wi_, wo_;
  const Eigen::MatrixXd& lt_;  // shared by every pair's block
  Eigen::MatrixXd u_;          // L^-1 h for the pair's three rows (N x 3)
  double sqrt_d_;
};

void refine_basis_jointly(const Tabulation& t, const Eigen::MatrixXd& w, const AngularDomain& domain,
                          std::vector<CookTorrance>& basis, int iterations) {
  const Eigen::MatrixXd ws = w * t.inv_norm2.asDiagonal();
  Eigen::MatrixXd gram = ws * w.transpose();
  gram.diagonal().array() += 1e-12 * gram.diagonal().maxCoeff();  // unused terms leave G singular
  const Eigen::LLT<Eigen::MatrixXd> llt(gram);
  const Eigen::MatrixXd u = llt.matrixL().solve((t.y * ws.transpose()).transpose());  // N x rows
  const Eigen::MatrixXd lt = llt.matrixU();
  std::vector<std::array<double, kParams>> v(basis.size());
  for (std::size_t m = 0; m < basis.size(); ++m) basis[m].to_values(v[m]);
  ceres::Problem problem;
  const std::size_t ni = domain.incident.size();
  std::vector<double*> blocks;
  for (auto& b : v) blocks.push_back(b.data());
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i) {
      const Eigen::Index p = Eigen::Index(domain.pair_index(i, o));
      problem.AddResidualBlock(new JointCost(domain.incident.directions[i], domain.outgoing.directions[o], lt,
                                             u.middleCols(3 * p, 3), std::sqrt(domain.pair_weight(i, o))),
                               nullptr, blocks);
    }
  for (double* b : blocks) set_bounds(problem, b);
  ceres::Solver::Options so = solver_options(iterations);
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;  // 8 N unknowns, many residuals
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (std::size_t m = 0; m < basis.size(); ++m) basis[m] = CookTorrance::from_values(v[m]);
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
  grid.validate("basis fit options: grid");
}

BasisFit fit_brdf_basis(const std::vector<BrdfSamples>& measured, const BasisFitOptions& options) {
  options.validate();
  if (int(measured.size()) < options.terms)
    throw Error("basis fit: " + std::to_string(measured.size()) + " combinations cannot determine " +
                std::to_string(options.terms) + " basis BRDFs");
  const AngularDomain domain = basis_fit_domain(options);
  const Tabulation t = tabulate(measured, domain);
  const Eigen::Index count = t.y.cols();
  const int restarts = options.restarts, total_steps = 1 + restarts + options.refine_rounds;
  int step = 0;

  // Starting bases: the hull's vertices (successive projection), and ACLS
  // from several random starts on an evenly spread subset (it only has to
  // find the basin; the refinement below sees every combination). Each start
  // is converted to Cook-Torrance and the best one refined.
  std::vector<Eigen::Index> all(static_cast<std::size_t>(count));
  std::iota(all.begin(), all.end(), Eigen::Index(0));
  std::vector<Eigen::Index> subset;
  // A seeded random subset: regular strides alias with the chart's grid.
  subset = all;
  std::shuffle(subset.begin(), subset.end(), std::mt19937_64(options.seed));
  subset.resize(std::size_t(std::min<Eigen::Index>(count, 512)));
  std::sort(subset.begin(), subset.end());
  std::vector<Eigen::MatrixXd> starts = {successive_projection(t, options.terms)};
  BasisFit fit;
  fit.summary.acls_error = std::numeric_limits<double>::infinity();
  for (int r = 0; r < restarts; ++r) {
    AclsResult a = acls(t, subset, options.terms, options.acls_iterations, options.seed * 1000003u + std::uint64_t(r));
    fit.summary.acls_error = std::min(fit.summary.acls_error, std::sqrt(a.objective / double(subset.size())));
    starts.push_back(std::move(a.basis));
  }
  Eigen::MatrixXd w(options.terms, count);
  double objective = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < starts.size(); ++k) {
    std::vector<CookTorrance> basis(std::size_t(options.terms));
    tbb::parallel_for(0, options.terms, [&](int m) { basis[std::size_t(m)] = fit_column(starts[k].col(m), domain); });
    Eigen::MatrixXd wk(options.terms, count);
    const double e = solve_weights(t, tabulate_basis(basis, domain), all, wk);
    if (e < objective) {
      objective = e;
      fit.basis = std::move(basis);
      w = std::move(wk);
      fit.summary.best_restart = int(k);
    }
    if (options.progress) options.progress(std::size_t(++step), std::size_t(total_steps));
  }
  fit.summary.termination = "round limit";
  for (int round = 0; round < options.refine_rounds; ++round) {
    std::vector<CookTorrance> trial = fit.basis;
    refine_basis_jointly(t, w, domain, trial, 4);
    Eigen::MatrixXd trial_w(options.terms, count);
    const double next = solve_weights(t, tabulate_basis(trial, domain), all, trial_w);
    fit.summary.refine_rounds = round + 1;
    if (options.progress) options.progress(std::size_t(++step), std::size_t(total_steps));
    if (next < objective) {
      fit.basis = std::move(trial);
      w = std::move(trial_w);
    }
    if (objective - next < 1e-3 * objective) {
      fit.summary.termination = "converged (error change below 0.1% in a round)";
      objective = std::min(objective, next);
      break;
    }
    objective = next;
  }
  if (options.progress) options.progress(std::size_t(total_steps), std::size_t(total_steps));

  fit.weights = w.transpose();
  const Eigen::MatrixXd b = tabulate_basis(fit.basis, domain);
  fit.errors.resize(std::size_t(count));
  tbb::parallel_for(Eigen::Index(0), count, [&](Eigen::Index c) {
    const Eigen::VectorXd mix = b * w.col(c);
    const BrdfSamples approx = Eigen::Map<const BrdfSamples>(mix.data(), mix.size() / 3, 3);
    fit.errors[std::size_t(c)] = relative_brdf_error(measured[std::size_t(c)], approx, domain);
  });
  std::vector<double> sorted = fit.errors;
  std::sort(sorted.begin(), sorted.end());
  fit.summary.combinations = int(count);
  fit.summary.mean_error = std::accumulate(sorted.begin(), sorted.end(), 0.0) / double(sorted.size());
  fit.summary.p95_error = sorted[std::min(sorted.size() - 1, std::size_t(0.95 * double(sorted.size())))];
  fit.summary.max_error = sorted.back();
  return fit;
}

}  // namespace biscale::gamut

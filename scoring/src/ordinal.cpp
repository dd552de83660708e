#include "eti/scoring/ordinal.hpp"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>

namespace eti::scoring {
namespace {
using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

double logistic(double z) {
  if (z >= 0) return 1.0 / (1.0 + std::exp(-z));
  const double e = std::exp(z);
  return e / (1.0 + e);
}
constexpr double kInf = std::numeric_limits<double>::infinity();

// Logistic CDF and its complement from one exp, accurate in both tails.
inline void logistic_pair(double z, double* cdf, double* complement) {
  if (z == kInf) {
    *cdf = 1;
    *complement = 0;
    return;
  }
  if (z == -kInf) {
    *cdf = 0;
    *complement = 1;
    return;
  }
  const double e = std::exp(-std::fabs(z));
  const double big = 1 / (1 + e), small = e / (1 + e);
  *cdf = z >= 0 ? big : small;
  *complement = z >= 0 ? small : big;
}

// The data on the standardized scale, optional 0/1 row weights (for leave-one-cluster-out), and the per-row
// quantities of the last evaluated point.
struct Problem {
  std::shared_ptr<const MatrixXd> z_data;  // standardized design, shared (not copied) by the CV folds
  const MatrixXd& z() const { return *z_data; }
  VectorXd mean, scale;
  const std::vector<int>* category = nullptr;
  const std::vector<int>* cluster = nullptr;
  const VectorXd* weights = nullptr;
  int levels = 0;
  int clusters = 0;
  Index n() const { return z_data->rows(); }
  Index p() const { return z_data->cols(); }
  Index q() const { return levels - 1 + z_data->cols(); }
  double weight(Index i) const { return weights ? (*weights)[i] : 1.0; }

  // Workspace of the last evaluate(): CDF and complement at the upper and lower cut of each row's category.
  mutable VectorXd eta, f_hi, f_lo, c_hi, c_lo, prob;
};

std::string column_label(const FitOptions& options, Index k) {
  if (options.column_names && static_cast<std::size_t>(k) < options.column_names->size())
    return fmt::format("'{}'", (*options.column_names)[static_cast<std::size_t>(k)]);
  return fmt::format("{}", k + 1);
}

bool thresholds_increasing(const VectorXd& theta, int levels) {
  for (int j = 0; j < levels - 1; ++j)
    if (!std::isfinite(theta[j])) return false;
  for (int j = 1; j < levels - 1; ++j)
    if (!(theta[j] > theta[j - 1])) return false;
  return true;
}

// Weighted log-likelihood at theta (standardized); -inf when a probability underflows or the thresholds are
// not ordered. Leaves the per-row CDFs in the workspace for derivatives().
double evaluate(const Problem& pr, const VectorXd& theta) {
  if (!thresholds_increasing(theta, pr.levels) || !theta.allFinite()) return -kInf;
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p();
  if (p)
    pr.eta.noalias() = pr.z() * theta.tail(p);
  else
    pr.eta.setZero(n);
  // One fused pass: the CDF and complement at the upper and lower cut of each row's category (+-inf at the
  // ends), the category probability and the log-likelihood.
  pr.f_hi.resize(n);
  pr.f_lo.resize(n);
  pr.c_hi.resize(n);
  pr.c_lo.resize(n);
  pr.prob.resize(n);
  const double* weights = pr.weights ? pr.weights->data() : nullptr;
  const int* category = pr.category->data();
  double total = 0, product = 1;
  bool positive = true;
  for (Index i = 0; i < n; ++i) {
    const int c = category[i];
    double f_hi = 1, c_hi = 0, f_lo = 0, c_lo = 1;
    if (c < k1) logistic_pair(theta[c] + pr.eta[i], &f_hi, &c_hi);
    if (c > 0) logistic_pair(theta[c - 1] + pr.eta[i], &f_lo, &c_lo);
    pr.f_hi[i] = f_hi;
    pr.c_hi[i] = c_hi;
    pr.f_lo[i] = f_lo;
    pr.c_lo[i] = c_lo;
    // P(lo < Z <= hi), from the complements in the upper tail.
    const double prob = f_lo > 0.5 ? c_lo - c_hi : f_hi - f_lo;
    pr.prob[i] = prob;
    if (weights && weights[i] == 0) continue;
    if (!(prob > 0)) {
      positive = false;
      continue;
    }
    if (weights && weights[i] != 1) {
      total += weights[i] * std::log(prob);
      continue;
    }
    // Products of probabilities, with one log per ~tens of rows: log is the costliest operation here. The
    // product is flushed before it could underflow, so this equals the sum of logs up to rounding.
    product *= prob;
    if (product < 1e-200) {
      total += std::log(product);
      product = 1;
    }
  }
  total += std::log(product);
  if (!positive) return -kInf;
  return std::isfinite(total) ? total : -kInf;
}

// Gradient and (optionally) observed information (negative Hessian) at the point of the last evaluate().
void derivatives(const Problem& pr, const VectorXd& theta, VectorXd* gradient, MatrixXd* information) {
  (void)theta;
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p(), q = pr.q();
  VectorXd r(n), w(n);
  MatrixXd u;
  if (information) u = MatrixXd::Zero(n, k1);  // threshold-coefficient information, per row
  MatrixXd info_aa = MatrixXd::Zero(k1, k1);
  VectorXd grad_a = VectorXd::Zero(k1);
  for (Index i = 0; i < n; ++i) {
    const double weight = pr.weight(i);
    if (weight == 0) {
      r[i] = w[i] = 0;
      continue;
    }
    const int c = (*pr.category)[static_cast<std::size_t>(i)];
    const double prob = pr.prob[i];
    const double f_hi = pr.f_hi[i] * pr.c_hi[i], f_lo = pr.f_lo[i] * pr.c_lo[i];                    // densities
    const double d_hi = f_hi * (pr.c_hi[i] - pr.f_hi[i]), d_lo = f_lo * (pr.c_lo[i] - pr.f_lo[i]);  // f'
    r[i] = weight * (f_hi - f_lo) / prob;
    const double rr = (f_hi - f_lo) / prob;
    w[i] = weight * std::max(0.0, rr * rr - (d_hi - d_lo) / prob);  // -d2 log p / d eta2 >= 0 (log-concavity)
    if (c < k1) grad_a[c] += weight * f_hi / prob;
    if (c > 0) grad_a[c - 1] -= weight * f_lo / prob;
    if (!information) continue;
    if (c < k1) {
      u(i, c) = -weight * (d_hi - f_hi * rr) / prob;
      info_aa(c, c) += -weight * (d_hi / prob - f_hi * f_hi / (prob * prob));
    }
    if (c > 0) {
      u(i, c - 1) = -weight * (f_lo * rr - d_lo) / prob;
      info_aa(c - 1, c - 1) += -weight * (-d_lo / prob - f_lo * f_lo / (prob * prob));
    }
    if (c > 0 && c < k1) {
      info_aa(c, c - 1) += -weight * (f_hi * f_lo / (prob * prob));
      info_aa(c - 1, c) += -weight * (f_hi * f_lo / (prob * prob));
    }
  }
  gradient->resize(q);
  gradient->head(k1) = grad_a;
  if (p) gradient->tail(p).noalias() = pr.z().transpose() * r;
  if (!information) return;
  information->resize(q, q);
  information->topLeftCorner(k1, k1) = info_aa;
  if (p) {
    const MatrixXd root_weighted = pr.z().array().colwise() * w.array().sqrt();
    auto block = information->bottomRightCorner(p, p);
    block.setZero();
    block.selfadjointView<Eigen::Lower>().rankUpdate(root_weighted.transpose());
    block.triangularView<Eigen::StrictlyUpper>() = block.transpose();
    // One matrix-vector product per threshold: a product with a K-1 column matrix would pack the whole design.
    for (int j = 0; j < k1; ++j) information->block(k1, j, p, 1).noalias() = pr.z().transpose() * u.col(j);
    information->topRightCorner(k1, p) = information->bottomLeftCorner(p, k1).transpose();
  }
}

// Per-observation category probabilities and densities at the thresholds: row i holds p_0..p_{K-1} and
// f_0..f_{K-2}.
void probabilities_and_densities(const Problem& pr, const VectorXd& theta, MatrixXd* probs, MatrixXd* dens) {
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p();
  const VectorXd eta = p ? VectorXd(pr.z() * theta.tail(p)) : VectorXd::Zero(n);
  probs->resize(n, pr.levels);
  dens->resize(n, k1);
  std::vector<double> cdf(static_cast<std::size_t>(k1)), comp(static_cast<std::size_t>(k1));
  for (Index i = 0; i < n; ++i) {
    for (int j = 0; j < k1; ++j) {
      logistic_pair(theta[j] + eta[i], &cdf[static_cast<std::size_t>(j)], &comp[static_cast<std::size_t>(j)]);
      (*dens)(i, j) = cdf[static_cast<std::size_t>(j)] * comp[static_cast<std::size_t>(j)];
    }
    for (int c = 0; c < pr.levels; ++c) {
      const double f_hi = c < k1 ? cdf[static_cast<std::size_t>(c)] : 1.0,
                   c_hi = c < k1 ? comp[static_cast<std::size_t>(c)] : 0.0;
      const double f_lo = c > 0 ? cdf[static_cast<std::size_t>(c - 1)] : 0.0,
                   c_lo = c > 0 ? comp[static_cast<std::size_t>(c - 1)] : 1.0;
      (*probs)(i, c) = f_lo > 0.5 ? c_lo - c_hi : f_hi - f_lo;
    }
  }
}

// Expected (Fisher) information at theta, standardized scale.
MatrixXd expected_information(const Problem& pr, const MatrixXd& probs, const MatrixXd& dens) {
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p(), q = pr.q();
  VectorXd v(n);
  MatrixXd t(n, k1);
  MatrixXd info = MatrixXd::Zero(q, q);
  auto f = [&](Index i, int j) { return j >= 0 && j < k1 ? dens(i, j) : 0.0; };
  for (Index i = 0; i < n; ++i) {
    double vi = 0;
    for (int c = 0; c < pr.levels; ++c) {
      const double diff = f(i, c) - f(i, c - 1);
      vi += diff * diff / probs(i, c);
    }
    v[i] = vi;
    for (int j = 0; j < k1; ++j) {
      const double fj = f(i, j);
      t(i, j) = fj * (fj - f(i, j - 1)) / probs(i, j) - fj * (f(i, j + 1) - fj) / probs(i, j + 1);
      info(j, j) += fj * fj * (1 / probs(i, j) + 1 / probs(i, j + 1));
      if (j + 1 < k1) {
        const double off = -fj * f(i, j + 1) / probs(i, j + 1);
        info(j, j + 1) += off;
        info(j + 1, j) += off;
      }
    }
  }
  if (p) {
    const MatrixXd root_weighted = pr.z().array().colwise() * v.array().sqrt();
    auto block = info.bottomRightCorner(p, p);
    block.selfadjointView<Eigen::Lower>().rankUpdate(root_weighted.transpose());
    block.triangularView<Eigen::StrictlyUpper>() = block.transpose();
    for (int j = 0; j < k1; ++j) info.block(k1, j, p, 1).noalias() = pr.z().transpose() * t.col(j);
    info.topRightCorner(k1, p) = info.bottomLeftCorner(p, k1).transpose();
  }
  return info;
}

// Cluster-summed scores (G x q) at the point of the last evaluate(), from its per-row CDFs (no further exp).
MatrixXd cluster_scores(const Problem& pr) {
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p();
  MatrixXd scores = MatrixXd::Zero(pr.clusters, pr.q());
  for (Index i = 0; i < n; ++i) {
    const int c = (*pr.category)[static_cast<std::size_t>(i)];
    const int g = (*pr.cluster)[static_cast<std::size_t>(i)];
    const double f_hi = pr.f_hi[i] * pr.c_hi[i], f_lo = pr.f_lo[i] * pr.c_lo[i];  // densities
    const double prob = pr.prob[i];
    if (c < k1) scores(g, c) += f_hi / prob;
    if (c > 0) scores(g, c - 1) -= f_lo / prob;
    if (p) scores.row(g).tail(p) += ((f_hi - f_lo) / prob) * pr.z().row(i);
  }
  return scores;
}

// Bell-McCaffrey (CR2) meat: per cluster, the GEE residuals of the K-1 category indicators, whitened by V^-1/2,
// are premultiplied by (I - H_gg)^-1/2 with H_gg = V^-1/2 D A^-1 D' V^-1/2.
MatrixXd cr2_meat(const Problem& pr, const MatrixXd& probs, const MatrixXd& dens, const MatrixXd& a_inverse) {
  const int k1 = pr.levels - 1;
  const Index q = pr.q(), p = pr.p();
  std::vector<std::vector<Index>> members(static_cast<std::size_t>(pr.clusters));
  for (Index i = 0; i < pr.n(); ++i)
    members[static_cast<std::size_t>((*pr.cluster)[static_cast<std::size_t>(i)])].push_back(i);
  MatrixXd meat = MatrixXd::Zero(q, q);
  auto f = [&](Index i, int j) { return j >= 0 && j < k1 ? dens(i, j) : 0.0; };
  for (const auto& rows : members) {
    const Index m = static_cast<Index>(rows.size()) * k1;
    if (m == 0) continue;
    MatrixXd d_white(m, q);
    VectorXd e_white(m);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const Index i = rows[r];
      MatrixXd d(k1, q);  // d mu_c / d theta for the first K-1 categories
      d.setZero();
      VectorXd mu(k1), resid(k1);
      const int y = (*pr.category)[static_cast<std::size_t>(i)];
      for (int c = 0; c < k1; ++c) {
        mu[c] = probs(i, c);
        resid[c] = (y == c ? 1.0 : 0.0) - mu[c];
        d(c, c) += f(i, c);
        if (c > 0) d(c, c - 1) -= f(i, c - 1);
        if (p) d.row(c).tail(p) = (f(i, c) - f(i, c - 1)) * pr.z().row(i);
      }
      const MatrixXd v = MatrixXd(mu.asDiagonal()) - mu * mu.transpose();
      Eigen::SelfAdjointEigenSolver<MatrixXd> eig(v);
      if (eig.eigenvalues().minCoeff() <= 0) throw FitError("CR2: a fitted category probability is 0 or 1");
      const MatrixXd v_inv_sqrt = eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() *
                                  eig.eigenvectors().transpose();
      d_white.middleRows(static_cast<Index>(r) * k1, k1) = v_inv_sqrt * d;
      e_white.segment(static_cast<Index>(r) * k1, k1) = v_inv_sqrt * resid;
    }
    const MatrixXd h = d_white * a_inverse * d_white.transpose();
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(MatrixXd::Identity(m, m) - h);
    if (eig.eigenvalues().minCoeff() <= 1e-12) throw FitError("CR2: a cluster has leverage 1 (I - H_gg singular)");
    const MatrixXd adjust =
        eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
    const VectorXd score = d_white.transpose() * (adjust * e_white);
    meat.noalias() += score * score.transpose();
  }
  return meat;
}

// Jacobian of the original-scale parameters with respect to the standardized ones.
MatrixXd destandardize_jacobian(const Problem& pr) {
  const int k1 = pr.levels - 1;
  const Index p = pr.p();
  MatrixXd jac = MatrixXd::Identity(pr.q(), pr.q());
  for (Index k = 0; k < p; ++k) {
    jac(k1 + k, k1 + k) = 1 / pr.scale[k];
    for (int j = 0; j < k1; ++j) jac(j, k1 + k) = -pr.mean[k] / pr.scale[k];
  }
  return jac;
}
}  // namespace

std::string_view covariance_name(Covariance covariance) {
  switch (covariance) {
    case Covariance::cr0:
      return "CR0";
    case Covariance::cr1:
      return "CR1";
    case Covariance::cr2:
      return "CR2";
  }
  return "?";
}

Covariance parse_covariance(std::string_view text) {
  std::string upper(text);
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (upper == "CR0") return Covariance::cr0;
  if (upper == "CR1") return Covariance::cr1;
  if (upper == "CR2") return Covariance::cr2;
  throw Error(fmt::format("unknown covariance '{}' (use CR0, CR1 or CR2)", text));
}

Reference parse_reference(std::string_view text) {
  std::string lower(text);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "normal") return Reference::normal;
  if (lower == "t") return Reference::t;
  throw Error(fmt::format("unknown reference '{}' (use normal or t)", text));
}

double chi2_upper_tail(double chi2, double df) { return gsl_cdf_chisq_Q(chi2, df); }

namespace {
// Two-sided p of a Wald chi-square: chi-square(1), or F(1, df) = the square of a t with df.
double wald_p(double chi2, int reference_df) {
  return reference_df > 0 ? gsl_cdf_fdist_Q(chi2, 1.0, reference_df) : chi2_upper_tail(chi2, 1);
}
}  // namespace

std::string OrdinalFit::reference_name() const {
  return reference_df > 0 ? fmt::format("t({})", reference_df) : "normal";
}

Eigen::VectorXd OrdinalFit::parameters() const {
  VectorXd all(parameter_count());
  all << thresholds, coefficients;
  return all;
}
double OrdinalFit::threshold_se(int j) const { return std::sqrt(robust_covariance(j, j)); }
double OrdinalFit::coefficient_se(int k) const {
  const Index i = thresholds.size() + k;
  return std::sqrt(robust_covariance(i, i));
}
double OrdinalFit::coefficient_chi2(int k) const {
  const double se = coefficient_se(k);
  return coefficients[k] * coefficients[k] / (se * se);
}
double OrdinalFit::coefficient_p(int k) const { return wald_p(coefficient_chi2(k), reference_df); }
double OrdinalFit::threshold_p(int j) const {
  const double t = thresholds[j] / threshold_se(j);
  return wald_p(t * t, reference_df);
}

void category_probabilities(const Eigen::VectorXd& thresholds, double linear_predictor, double* probabilities) {
  const Index k1 = thresholds.size();
  double previous = 0;
  for (Index j = 0; j < k1; ++j) {
    const double cumulative = logistic(thresholds[j] + linear_predictor);
    probabilities[j] = std::max(0.0, cumulative - previous);
    previous = cumulative;
  }
  probabilities[k1] = k1 > 0 ? logistic(-(thresholds[k1 - 1] + linear_predictor)) : 1.0;
}

int most_probable(const double* probabilities, int levels, double tie_tolerance) {
  int best = 0;
  for (int c = 1; c < levels; ++c)
    if (probabilities[c] > probabilities[best] + tie_tolerance) best = c;
  return best;
}

namespace {
// Standardizes x into pr (throws on constant columns) and returns the starting point: marginal cumulative logits
// and zero slopes, or the warm start mapped to the standardized scale when it is better.
VectorXd prepare(Problem& pr, const MatrixXd& x, const std::vector<int>& counts, const FitOptions& options) {
  const Index n = x.rows(), p = x.cols();
  const int k1 = pr.levels - 1;
  pr.mean = p ? VectorXd(x.colwise().mean().transpose()) : VectorXd();
  pr.scale.resize(p);
  for (Index k = 0; k < p; ++k) {
    const double sd = std::sqrt((x.col(k).array() - pr.mean[k]).square().sum() / static_cast<double>(n));
    if (!(sd > 1e-12 * std::max(1.0, std::fabs(pr.mean[k]))))
      throw FitError(fmt::format("column {} is constant", column_label(options, k)));
    pr.scale[k] = sd;
  }
  pr.z_data = std::make_shared<const MatrixXd>(
      p ? MatrixXd((x.rowwise() - pr.mean.transpose()).array().rowwise() / pr.scale.transpose().array())
        : MatrixXd(n, 0));
  VectorXd theta(pr.q());
  double cumulative = 0, total = 0;
  for (int c : counts) total += c;
  for (int j = 0; j < k1; ++j) {
    cumulative += counts[static_cast<std::size_t>(j)];
    const double share = cumulative / total;
    theta[j] = std::log(share / (1 - share));
  }
  if (p) theta.tail(p).setZero();
  if (options.start && options.start->size() == pr.q()) {
    VectorXd warm(pr.q());
    const VectorXd b = options.start->tail(p);
    const double shift = p ? b.dot(pr.mean) : 0.0;
    for (int j = 0; j < k1; ++j) warm[j] = (*options.start)[j] + shift;
    if (p) warm.tail(p) = b.cwiseProduct(pr.scale);
    if (warm.allFinite() && std::isfinite(evaluate(pr, warm))) theta = warm;
  }
  return theta;
}

// Newton-Raphson with step halving on the log-likelihood; thresholds stay increasing because an unordered
// point has log-likelihood -inf and is halved away. Returns the iteration count.
int newton(const Problem& pr, VectorXd& theta, double* ll_out, const FitOptions& options) {
  double ll = evaluate(pr, theta);
  if (!std::isfinite(ll)) throw FitError("non-finite log-likelihood at the starting values");
  VectorXd gradient;
  MatrixXd information;
  for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
    // The workspace describes theta: it was the last point evaluated (start, or the accepted candidate).
    derivatives(pr, theta, &gradient, &information);
    if (!gradient.allFinite() || !information.allFinite()) throw FitError("non-finite gradient or information");
    Eigen::LLT<MatrixXd> llt(information);
    if (llt.info() != Eigen::Success || llt.rcond() < 1e-13)
      throw FitError("singular information matrix (constant, duplicated or collinear terms, or separation)");
    const VectorXd step = llt.solve(gradient);
    double scale = 1;
    VectorXd candidate = theta + step;
    double ll_new = evaluate(pr, candidate);
    int halvings = 0;
    while (!(ll_new >= ll - 1e-12 * (1 + std::fabs(ll)))) {
      if (++halvings > 40) throw FitError("step halving failed to increase the log-likelihood");
      scale /= 2;
      candidate = theta + scale * step;
      ll_new = evaluate(pr, candidate);
    }
    theta = candidate;
    ll = ll_new;
    // On the standardized scale a slope of 50 per SD (or a threshold logit of 50) means fitted probabilities
    // of 0 or 1: (quasi-)separation, whose MLE does not exist.
    if (theta.cwiseAbs().maxCoeff() > 50)
      throw FitError("diverging estimate (separation: some scores are predicted with certainty)");
    if ((scale * step).cwiseAbs().maxCoeff() < options.step_tolerance) {
      *ll_out = ll;
      return iteration;
    }
  }
  throw FitError(fmt::format("did not converge in {} iterations (separation?)", options.max_iterations));
}

VectorXd to_original(const Problem& pr, const VectorXd& theta) {
  const int k1 = pr.levels - 1;
  const Index p = pr.p();
  VectorXd out(pr.q());
  const VectorXd b = p ? VectorXd(theta.tail(p).cwiseQuotient(pr.scale)) : VectorXd();
  const double shift = p ? b.dot(pr.mean) : 0.0;
  for (int j = 0; j < k1; ++j) out[j] = theta[j] - shift;
  if (p) out.tail(p) = b;
  return out;
}

std::vector<int> check_inputs(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                              const std::vector<int>& cluster, int* clusters) {
  const Index n = x.rows();
  if (levels < 2) throw FitError("fewer than two score levels");
  if (static_cast<Index>(category.size()) != n || static_cast<Index>(cluster.size()) != n)
    throw FitError("design, scores and clusters differ in length");
  std::vector<int> counts(static_cast<std::size_t>(levels), 0);
  *clusters = 0;
  for (Index i = 0; i < n; ++i) {
    const int c = category[static_cast<std::size_t>(i)];
    if (c < 0 || c >= levels) throw FitError(fmt::format("category {} outside 0..{}", c, levels - 1));
    ++counts[static_cast<std::size_t>(c)];
    *clusters = std::max(*clusters, cluster[static_cast<std::size_t>(i)] + 1);
  }
  for (int c = 0; c < levels; ++c)
    if (counts[static_cast<std::size_t>(c)] == 0)
      throw FitError(fmt::format("score level {} has no observations", c + 1));
  if (!x.allFinite()) throw FitError("non-finite value in the design");
  return counts;
}
// Checks the inputs and points a problem at them (prepare() standardizes the design); `counts` gets the number of
// observations per score level.
Problem checked_problem(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                        const std::vector<int>& cluster, std::vector<int>* counts) {
  Problem pr;
  *counts = check_inputs(x, category, levels, cluster, &pr.clusters);
  pr.category = &category;
  pr.cluster = &cluster;
  pr.levels = levels;
  return pr;
}
}  // namespace

OrdinalFit fit_ordinal(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                       const std::vector<int>& cluster, const FitOptions& options) {
  const Index n = x.rows(), p = x.cols();
  const int k1 = levels - 1;
  std::vector<int> counts;
  Problem pr = checked_problem(x, category, levels, cluster, &counts);
  VectorXd theta = prepare(pr, x, counts, options);
  double ll = 0;
  const int iterations = newton(pr, theta, &ll, options);

  OrdinalFit fit;
  fit.levels = levels;
  fit.iterations = iterations;
  fit.log_likelihood = ll;
  fit.covariance = options.covariance;
  if (options.reference == Reference::t) {
    if (pr.clusters < 2) throw FitError("a t reference needs at least two clusters");
    fit.reference_df = pr.clusters - 1;
  }
  const VectorXd original = to_original(pr, theta);
  if (!original.allFinite()) throw FitError("non-finite estimate");
  fit.thresholds = original.head(k1);
  fit.coefficients = original.tail(p);

  if (options.compute_covariance) {
    const MatrixXd jac = destandardize_jacobian(pr);
    MatrixXd probs, dens;
    probabilities_and_densities(pr, theta, &probs, &dens);
    const MatrixXd a = expected_information(pr, probs, dens);
    Eigen::LLT<MatrixXd> llt(a);
    if (llt.info() != Eigen::Success || llt.rcond() < 1e-13) throw FitError("singular expected information");
    const MatrixXd a_inverse = llt.solve(MatrixXd::Identity(pr.q(), pr.q()));
    MatrixXd meat;
    if (options.covariance == Covariance::cr2) {
      meat = cr2_meat(pr, probs, dens, a_inverse);
    } else {
      const MatrixXd scores = cluster_scores(pr);  // newton() evaluated theta last
      meat = scores.transpose() * scores;
      if (options.covariance == Covariance::cr1) {
        if (pr.clusters < 2 || n <= pr.q())
          throw FitError("CR1 needs at least two clusters and more trials than parameters");
        meat *= static_cast<double>(pr.clusters) / (pr.clusters - 1) * static_cast<double>(n - 1) /
                static_cast<double>(n - pr.q());
      }
    }
    const MatrixXd robust = a_inverse * meat * a_inverse;
    fit.robust_covariance = jac * robust * jac.transpose();
    fit.model_covariance = jac * a_inverse * jac.transpose();
    if (!fit.robust_covariance.allFinite()) throw FitError("non-finite covariance");
    for (Index k = 0; k < pr.q(); ++k)
      if (!(fit.robust_covariance(k, k) > 0)) throw FitError("robust variance is not positive");
  }
  return fit;
}

namespace {
// The full-data problem at its estimate, shared read-only by every leave-one-cluster-out fold.
struct LosoBase {
  Problem pr;
  std::vector<int> counts;                  // observations per level
  std::vector<std::vector<Index>> members;  // rows of each cluster
  VectorXd theta;                           // full-data estimate, standardized
  double ll = 0;
  VectorXd gradient;     // ~0 at the estimate
  MatrixXd information;  // observed
  std::string failure;   // non-empty: no usable starting point, so no fold can be refitted
};

// One cluster's share of the log-likelihood, gradient and observed information at theta, from its own rows.
struct ClusterShare {
  double ll = 0;
  VectorXd gradient;
  MatrixXd information;
};

ClusterShare cluster_share(const LosoBase& base, const std::vector<Index>& rows, const VectorXd& theta) {
  Problem held;
  held.levels = base.pr.levels;
  held.clusters = 1;
  std::vector<int> held_category, held_cluster(rows.size(), 0);
  MatrixXd held_z(static_cast<Index>(rows.size()), base.pr.p());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    held_category.push_back((*base.pr.category)[static_cast<std::size_t>(rows[r])]);
    held_z.row(static_cast<Index>(r)) = base.pr.z().row(rows[r]);
  }
  held.z_data = std::make_shared<const MatrixXd>(std::move(held_z));
  held.category = &held_category;
  held.cluster = &held_cluster;
  ClusterShare share;
  share.ll = evaluate(held, theta);
  derivatives(held, theta, &share.gradient, &share.information);
  return share;
}

LosoBase loso_base(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                   const std::vector<int>& cluster, const OrdinalFit& full_fit) {
  LosoBase base;
  base.pr = checked_problem(x, category, levels, cluster, &base.counts);
  FitOptions options;
  const VectorXd start = full_fit.parameters();
  options.start = &start;
  base.theta = prepare(base.pr, x, base.counts, options);
  try {
    double ll = 0;
    newton(base.pr, base.theta, &ll, options);  // polishes the warm start (usually zero or one step)
  } catch (const FitError&) {
    // Keep the start: each fold's iterations use that fold's exact gradient, so they need no polished start.
    base.theta = prepare(base.pr, x, base.counts, options);
  }
  base.ll = evaluate(base.pr, base.theta);
  if (!std::isfinite(base.ll)) {
    base.failure = "non-finite log-likelihood at the full-data estimate";
    return base;
  }
  derivatives(base.pr, base.theta, &base.gradient, &base.information);
  base.members.resize(static_cast<std::size_t>(base.pr.clusters));
  for (Index i = 0; i < base.pr.n(); ++i)
    base.members[static_cast<std::size_t>(cluster[static_cast<std::size_t>(i)])].push_back(i);
  return base;
}

bool every_level_left(const LosoBase& base, const std::vector<Index>& held_out) {
  std::vector<int> fold_counts = base.counts;
  for (Index i : held_out) --fold_counts[static_cast<std::size_t>((*base.pr.category)[static_cast<std::size_t>(i)])];
  return std::all_of(fold_counts.begin(), fold_counts.end(), [](int c) { return c > 0; });
}

// Chord iterations with the fold's information at the full estimate: the same fixed point as Newton, contracting
// by about the cluster's share of the information per step. The fold's quantities at the full estimate are the
// full ones minus the cluster's share, so the first step costs no pass over the data. False when it stalls.
bool chord_iterations(const LosoBase& base, const Problem& fold, const ClusterShare& share, VectorXd& theta) {
  const double step_tolerance = FitOptions{}.step_tolerance;
  VectorXd fold_gradient = base.gradient - share.gradient;
  double fold_ll = base.ll - share.ll;
  Eigen::LLT<MatrixXd> llt(base.information - share.information);
  if (!std::isfinite(fold_ll) || llt.info() != Eigen::Success || llt.rcond() <= 1e-13) return false;
  for (int it = 0; it < 50; ++it) {
    const VectorXd step = llt.solve(fold_gradient);
    if (step.cwiseAbs().maxCoeff() < step_tolerance) {
      theta += step;
      return true;
    }
    const VectorXd candidate = theta + step;
    const double ll_new = evaluate(fold, candidate);
    if (!(ll_new >= fold_ll - 1e-12 * (1 + std::fabs(fold_ll)))) return false;
    theta = candidate;
    fold_ll = ll_new;
    derivatives(fold, theta, &fold_gradient, nullptr);
  }
  return false;
}

ClusterRefit refit_cluster(const LosoBase& base, int g, VectorXd* standardized = nullptr) {
  ClusterRefit refit;
  const auto& held_out = base.members[static_cast<std::size_t>(g)];
  if (!every_level_left(base, held_out)) {
    refit.levels_missing = true;  // the caller refits such folds on the levels present
    return refit;
  }
  VectorXd theta = base.theta;
  Problem fold = base.pr;  // shares the standardized design; own workspace
  VectorXd weights = VectorXd::Ones(base.pr.n());
  for (Index i : held_out) weights[i] = 0;
  fold.weights = &weights;
  try {
    if (!chord_iterations(base, fold, cluster_share(base, held_out, base.theta), theta)) {
      double ll_fold = 0;
      newton(fold, theta, &ll_fold, FitOptions{});
    }
    if (!theta.allFinite()) throw FitError("non-finite estimate");
    refit.parameters = to_original(fold, theta);
    if (standardized) *standardized = theta;
  } catch (const FitError& error) {
    refit.failure = error.what();
  }
  return refit;
}

// One Newton step from the full estimate with the fold's exact gradient and information there (the full ones
// minus the cluster's share): it costs only the cluster's rows, and its error is O(|step|^2).
struct FreeStep {
  VectorXd theta;   // standardized
  double size = 0;  // largest component of the step
  bool ok = false;
};

FreeStep free_newton_step(const LosoBase& base, const std::vector<Index>& rows) {
  const ClusterShare share = cluster_share(base, rows, base.theta);
  Eigen::LLT<MatrixXd> llt(base.information - share.information);
  FreeStep free;
  if (!std::isfinite(base.ll - share.ll) || llt.info() != Eigen::Success || llt.rcond() <= 1e-13) return free;
  const VectorXd step = llt.solve(base.gradient - share.gradient);
  free.theta = base.theta + step;
  free.size = step.cwiseAbs().maxCoeff();
  free.ok = free.theta.allFinite();
  return free;
}

// Bound on the change of any of the cluster's cumulative logits when theta moves by at most `theta_error` per
// component (standardized scale): theta_error * (1 + the largest L1 norm of a standardized row).
double logit_error(const LosoBase& base, const std::vector<Index>& rows, double theta_error) {
  double widest = 0;
  for (Index i : rows) widest = std::max(widest, base.pr.z().row(i).lpNorm<1>());
  return theta_error * (1 + widest);
}

// The free step's error constant: exact refits of the folds with the largest free steps give
// |exact - free| / |step|^2; the largest ratio times a safety factor of 10, and at least 1. Those folds keep their
// exact refits.
double free_step_error_constant(const LosoBase& base, const std::vector<FreeStep>& steps,
                                std::vector<ClusterRefit>* refits, std::vector<char>* done) {
  constexpr int kCalibrationFolds = 8;
  std::vector<int> order;
  for (int g = 0; g < base.pr.clusters; ++g)
    if (steps[static_cast<std::size_t>(g)].ok) order.push_back(g);
  const std::size_t count = std::min<std::size_t>(order.size(), kCalibrationFolds);
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count), order.end(), [&](int a, int b) {
    const double sa = steps[static_cast<std::size_t>(a)].size, sb = steps[static_cast<std::size_t>(b)].size;
    return sa != sb ? sa > sb : a < b;
  });
  std::vector<double> ratio(count, 0.0);
#pragma omp parallel for schedule(dynamic) if (base.pr.n() >= kMinParallelTrials)
  for (std::size_t k = 0; k < count; ++k) {
    const int g = order[k];
    ClusterRefit& refit = (*refits)[static_cast<std::size_t>(g)];
    VectorXd exact;
    refit = refit_cluster(base, g, &exact);
    (*done)[static_cast<std::size_t>(g)] = 1;
    const FreeStep& free = steps[static_cast<std::size_t>(g)];
    if (!refit.parameters || !(free.size > 0)) continue;
    ratio[k] = (exact - free.theta).cwiseAbs().maxCoeff() / (free.size * free.size);
  }
  double constant = 1;
  for (double r : ratio) constant = std::max(constant, 10 * r);
  return constant;
}

// Folds whose free step is accepted by the check keep it; the others are refitted exactly.
void screened_refits(const LosoBase& base, const FoldCheck& accept, std::vector<ClusterRefit>* refits) {
  const int clusters = base.pr.clusters;
  std::vector<FreeStep> steps(static_cast<std::size_t>(clusters));
#pragma omp parallel for schedule(dynamic, 64) if (base.pr.n() >= kMinParallelTrials)
  for (int g = 0; g < clusters; ++g)
    if (every_level_left(base, base.members[static_cast<std::size_t>(g)]))
      steps[static_cast<std::size_t>(g)] = free_newton_step(base, base.members[static_cast<std::size_t>(g)]);
  std::vector<char> done(static_cast<std::size_t>(clusters), 0);
  const double constant = free_step_error_constant(base, steps, refits, &done);
#pragma omp parallel for schedule(dynamic, 16) if (base.pr.n() >= kMinParallelTrials)
  for (int g = 0; g < clusters; ++g) {
    if (done[static_cast<std::size_t>(g)]) continue;
    const FreeStep& free = steps[static_cast<std::size_t>(g)];
    ClusterRefit& refit = (*refits)[static_cast<std::size_t>(g)];
    if (free.ok) {
      const double error =
          logit_error(base, base.members[static_cast<std::size_t>(g)], constant * free.size * free.size);
      VectorXd parameters = to_original(base.pr, free.theta);
      if (error < kMaxFreeStepLogitError && accept(g, parameters, error)) {
        refit.parameters = std::move(parameters);
        refit.free_step = true;
        continue;
      }
    }
    refit = refit_cluster(base, g);
  }
}
}  // namespace

std::vector<ClusterRefit> leave_one_cluster_out(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                                                const std::vector<int>& cluster, const OrdinalFit& full_fit,
                                                const FoldCheck& accept_free_step) {
  const LosoBase base = loso_base(x, category, levels, cluster, full_fit);
  std::vector<ClusterRefit> refits(static_cast<std::size_t>(base.pr.clusters));
  if (!base.failure.empty()) {
    for (ClusterRefit& refit : refits) refit.failure = base.failure;
    return refits;
  }
  if (accept_free_step) {
    screened_refits(base, accept_free_step, &refits);
    return refits;
  }
  // Folds are independent; each writes only its own slot, so the result does not depend on the schedule.
#pragma omp parallel for schedule(dynamic) if (base.pr.n() >= kMinParallelTrials)
  for (int g = 0; g < base.pr.clusters; ++g) refits[static_cast<std::size_t>(g)] = refit_cluster(base, g);
  return refits;
}
}  // namespace eti::scoring

#include "eti/scoring/ordinal.hpp"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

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
double logistic_density(double z) {
  const double e = std::exp(-std::fabs(z));
  return e / ((1.0 + e) * (1.0 + e));
}

// P(z_lo < Z <= z_hi) for a standard logistic Z, accurate in both tails.
double interval_probability(double z_lo, double z_hi) {
  if (z_lo > 0) return logistic(-z_lo) - logistic(-z_hi);
  return logistic(z_hi) - logistic(z_lo);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Problem {
  MatrixXd z;  // standardized design
  VectorXd mean, scale;
  const std::vector<int>* category;
  const std::vector<int>* cluster;
  int levels;
  int clusters;
  Index n() const { return z.rows(); }
  Index p() const { return z.cols(); }
  Index q() const { return levels - 1 + z.cols(); }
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

// Log-likelihood at theta (standardized); -inf when a probability underflows or the thresholds are not ordered.
double log_likelihood(const Problem& pr, const VectorXd& theta) {
  if (!thresholds_increasing(theta, pr.levels)) return -kInf;
  const int k1 = pr.levels - 1;
  const VectorXd eta = pr.p() ? VectorXd(pr.z * theta.tail(pr.p())) : VectorXd::Zero(pr.n());
  double total = 0;
  for (Index i = 0; i < pr.n(); ++i) {
    const int c = (*pr.category)[static_cast<std::size_t>(i)];
    const double z_hi = c < k1 ? theta[c] + eta[i] : kInf;
    const double z_lo = c > 0 ? theta[c - 1] + eta[i] : -kInf;
    const double prob = interval_probability(z_lo, z_hi);
    if (!(prob > 0)) return -kInf;
    total += std::log(prob);
  }
  return std::isfinite(total) ? total : -kInf;
}

// Gradient and observed information (negative Hessian) of the log-likelihood at theta.
void gradient_and_information(const Problem& pr, const VectorXd& theta, VectorXd* gradient, MatrixXd* information) {
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p(), q = pr.q();
  const VectorXd eta = p ? VectorXd(pr.z * theta.tail(p)) : VectorXd::Zero(n);
  VectorXd r(n), w(n);
  MatrixXd u = MatrixXd::Zero(n, k1);  // information between thresholds and coefficients, per observation
  MatrixXd info_aa = MatrixXd::Zero(k1, k1);
  VectorXd grad_a = VectorXd::Zero(k1);
  for (Index i = 0; i < n; ++i) {
    const int c = (*pr.category)[static_cast<std::size_t>(i)];
    double f_hi = 0, f_lo = 0, d_hi = 0, d_lo = 0;
    const double z_hi = c < k1 ? theta[c] + eta[i] : kInf;
    const double z_lo = c > 0 ? theta[c - 1] + eta[i] : -kInf;
    if (c < k1) {
      f_hi = logistic_density(z_hi);
      d_hi = f_hi * (1 - 2 * logistic(z_hi));
    }
    if (c > 0) {
      f_lo = logistic_density(z_lo);
      d_lo = f_lo * (1 - 2 * logistic(z_lo));
    }
    const double prob = interval_probability(z_lo, z_hi);
    r[i] = (f_hi - f_lo) / prob;
    w[i] = r[i] * r[i] - (d_hi - d_lo) / prob;
    if (c < k1) {
      grad_a[c] += f_hi / prob;
      u(i, c) = -(d_hi / prob - f_hi * r[i]);
      info_aa(c, c) += -(d_hi / prob - f_hi * f_hi / (prob * prob));
    }
    if (c > 0) {
      grad_a[c - 1] -= f_lo / prob;
      u(i, c - 1) = -(-d_lo / prob + f_lo * r[i]);
      info_aa(c - 1, c - 1) += -(-d_lo / prob - f_lo * f_lo / (prob * prob));
    }
    if (c > 0 && c < k1) {
      info_aa(c, c - 1) += -(f_hi * f_lo / (prob * prob));
      info_aa(c - 1, c) += -(f_hi * f_lo / (prob * prob));
    }
  }
  gradient->resize(q);
  gradient->head(k1) = grad_a;
  information->resize(q, q);
  information->topLeftCorner(k1, k1) = info_aa;
  if (p) {
    gradient->tail(p).noalias() = pr.z.transpose() * r;
    const MatrixXd weighted = pr.z.array().colwise() * w.array();
    information->bottomRightCorner(p, p).noalias() = pr.z.transpose() * weighted;
    information->bottomLeftCorner(p, k1).noalias() = pr.z.transpose() * u;
    information->topRightCorner(k1, p) = information->bottomLeftCorner(p, k1).transpose();
  }
}

// Per-observation category probabilities and cumulative densities at theta: row i holds p_0..p_{K-1} and
// f_0..f_{K-2} (densities at the thresholds).
void probabilities_and_densities(const Problem& pr, const VectorXd& theta, MatrixXd* probs, MatrixXd* dens) {
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p();
  const VectorXd eta = p ? VectorXd(pr.z * theta.tail(p)) : VectorXd::Zero(n);
  probs->resize(n, pr.levels);
  dens->resize(n, k1);
  for (Index i = 0; i < n; ++i) {
    for (int j = 0; j < k1; ++j) (*dens)(i, j) = logistic_density(theta[j] + eta[i]);
    for (int c = 0; c < pr.levels; ++c) {
      const double z_hi = c < k1 ? theta[c] + eta[i] : kInf;
      const double z_lo = c > 0 ? theta[c - 1] + eta[i] : -kInf;
      (*probs)(i, c) = interval_probability(z_lo, z_hi);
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
    const MatrixXd weighted = pr.z.array().colwise() * v.array();
    info.bottomRightCorner(p, p).noalias() = pr.z.transpose() * weighted;
    info.bottomLeftCorner(p, k1).noalias() = pr.z.transpose() * t;
    info.topRightCorner(k1, p) = info.bottomLeftCorner(p, k1).transpose();
  }
  return info;
}

// Cluster-summed scores (G x q) at theta.
MatrixXd cluster_scores(const Problem& pr, const VectorXd& theta) {
  const int k1 = pr.levels - 1;
  const Index n = pr.n(), p = pr.p();
  const VectorXd eta = p ? VectorXd(pr.z * theta.tail(p)) : VectorXd::Zero(n);
  MatrixXd scores = MatrixXd::Zero(pr.clusters, pr.q());
  for (Index i = 0; i < n; ++i) {
    const int c = (*pr.category)[static_cast<std::size_t>(i)];
    const int g = (*pr.cluster)[static_cast<std::size_t>(i)];
    const double z_hi = c < k1 ? theta[c] + eta[i] : kInf;
    const double z_lo = c > 0 ? theta[c - 1] + eta[i] : -kInf;
    const double f_hi = c < k1 ? logistic_density(z_hi) : 0.0;
    const double f_lo = c > 0 ? logistic_density(z_lo) : 0.0;
    const double prob = interval_probability(z_lo, z_hi);
    if (c < k1) scores(g, c) += f_hi / prob;
    if (c > 0) scores(g, c - 1) -= f_lo / prob;
    if (p) scores.row(g).tail(p) += ((f_hi - f_lo) / prob) * pr.z.row(i);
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
        if (p) d.row(c).tail(p) = (f(i, c) - f(i, c - 1)) * pr.z.row(i);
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

double chi2_upper_tail(double chi2, double df) { return gsl_cdf_chisq_Q(chi2, df); }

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
double OrdinalFit::coefficient_p(int k) const { return chi2_upper_tail(coefficient_chi2(k), 1); }
double OrdinalFit::threshold_p(int j) const {
  const double t = thresholds[j] / threshold_se(j);
  return chi2_upper_tail(t * t, 1);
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

OrdinalFit fit_ordinal(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                       const std::vector<int>& cluster, const FitOptions& options) {
  const Index n = x.rows(), p = x.cols();
  if (levels < 2) throw FitError("fewer than two score levels");
  if (static_cast<Index>(category.size()) != n || static_cast<Index>(cluster.size()) != n)
    throw FitError("design, scores and clusters differ in length");
  const int k1 = levels - 1;
  std::vector<int> counts(static_cast<std::size_t>(levels), 0);
  int clusters = 0;
  for (Index i = 0; i < n; ++i) {
    const int c = category[static_cast<std::size_t>(i)];
    if (c < 0 || c >= levels) throw FitError(fmt::format("category {} outside 0..{}", c, levels - 1));
    ++counts[static_cast<std::size_t>(c)];
    clusters = std::max(clusters, cluster[static_cast<std::size_t>(i)] + 1);
  }
  for (int c = 0; c < levels; ++c)
    if (counts[static_cast<std::size_t>(c)] == 0)
      throw FitError(fmt::format("score level {} has no observations", c + 1));
  if (!x.allFinite()) throw FitError("non-finite value in the design");

  Problem pr;
  pr.category = &category;
  pr.cluster = &cluster;
  pr.levels = levels;
  pr.clusters = clusters;
  pr.mean = p ? VectorXd(x.colwise().mean().transpose()) : VectorXd();
  pr.scale.resize(p);
  for (Index k = 0; k < p; ++k) {
    const double sd = std::sqrt((x.col(k).array() - pr.mean[k]).square().sum() / static_cast<double>(n));
    if (!(sd > 1e-12 * std::max(1.0, std::fabs(pr.mean[k]))))
      throw FitError(fmt::format("column {} is constant", column_label(options, k)));
    pr.scale[k] = sd;
  }
  pr.z = p ? MatrixXd((x.rowwise() - pr.mean.transpose()).array().rowwise() / pr.scale.transpose().array())
           : MatrixXd(n, 0);

  // Start: marginal cumulative logits and zero slopes, or the warm start mapped to the standardized scale.
  VectorXd theta(pr.q());
  double cumulative = 0;
  for (int j = 0; j < k1; ++j) {
    cumulative += counts[static_cast<std::size_t>(j)];
    const double share = cumulative / static_cast<double>(n);
    theta[j] = std::log(share / (1 - share));
  }
  if (p) theta.tail(p).setZero();
  if (options.start && options.start->size() == pr.q()) {
    VectorXd warm(pr.q());
    const VectorXd b = options.start->tail(p);
    const double shift = p ? b.dot(pr.mean) : 0.0;
    for (int j = 0; j < k1; ++j) warm[j] = (*options.start)[j] + shift;
    if (p) warm.tail(p) = b.cwiseProduct(pr.scale);
    if (warm.allFinite() && log_likelihood(pr, warm) > log_likelihood(pr, theta)) theta = warm;
  }

  double ll = log_likelihood(pr, theta);
  if (!std::isfinite(ll)) throw FitError("non-finite log-likelihood at the starting values");
  VectorXd gradient;
  MatrixXd information;
  bool converged = false;
  int iteration = 0;
  for (; iteration < options.max_iterations && !converged; ++iteration) {
    gradient_and_information(pr, theta, &gradient, &information);
    if (!gradient.allFinite() || !information.allFinite()) throw FitError("non-finite gradient or information");
    Eigen::LLT<MatrixXd> llt(information);
    if (llt.info() != Eigen::Success || llt.rcond() < 1e-13)
      throw FitError("singular information matrix (constant, duplicated or collinear terms, or separation)");
    VectorXd step = llt.solve(gradient);
    double scale = 1;
    VectorXd candidate = theta + step;
    double ll_new = log_likelihood(pr, candidate);
    int halvings = 0;
    while (!(ll_new >= ll - 1e-12 * (1 + std::fabs(ll)))) {
      if (++halvings > 40) throw FitError("step halving failed to increase the log-likelihood");
      scale /= 2;
      candidate = theta + scale * step;
      ll_new = log_likelihood(pr, candidate);
    }
    theta = candidate;
    ll = ll_new;
    converged = (scale * step).cwiseAbs().maxCoeff() < options.step_tolerance;
    if (theta.tail(p).cwiseAbs().maxCoeff() > 1e4 && p) throw FitError("diverging coefficient (separation)");
  }
  if (!converged)
    throw FitError(fmt::format("did not converge in {} iterations (separation?)", options.max_iterations));

  OrdinalFit fit;
  fit.levels = levels;
  fit.iterations = iteration;
  fit.log_likelihood = ll;
  fit.covariance = options.covariance;
  const MatrixXd jac = destandardize_jacobian(pr);
  const VectorXd original = [&] {
    VectorXd out(pr.q());
    const VectorXd b = p ? VectorXd(theta.tail(p).cwiseQuotient(pr.scale)) : VectorXd();
    const double shift = p ? b.dot(pr.mean) : 0.0;
    for (int j = 0; j < k1; ++j) out[j] = theta[j] - shift;
    if (p) out.tail(p) = b;
    return out;
  }();
  fit.thresholds = original.head(k1);
  fit.coefficients = original.tail(p);
  if (!original.allFinite()) throw FitError("non-finite estimate");

  if (options.compute_covariance) {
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
      const MatrixXd scores = cluster_scores(pr, theta);
      meat = scores.transpose() * scores;
      if (options.covariance == Covariance::cr1) {
        if (clusters < 2 || n <= pr.q())
          throw FitError("CR1 needs at least two clusters and more trials than parameters");
        meat *= static_cast<double>(clusters) / (clusters - 1) * static_cast<double>(n - 1) /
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
}  // namespace eti::scoring

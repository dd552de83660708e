// The cumulative-logit fit against R's ordinal::clm (point estimates), against a direct numerical
// computation of the sandwich, and by parameter recovery on data simulated from a known model.
#include "eti/scoring/ordinal.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "eti/scoring/simulate.hpp"
#include "r_peer.hpp"
#include "trial_log_fixture.hpp"

namespace {
using eti::scoring::fit_ordinal;
using eti::scoring::FitError;
using eti::scoring::OrdinalFit;

eti::scoring::SimulatedOrdinal three_level_sample(std::uint64_t seed, int subjects = 20, int trials = 6) {
  Eigen::VectorXd thresholds(2), coefficients(3);
  thresholds << -0.8, 0.9;
  coefficients << 0.9, -0.6, 0.3;
  return eti::scoring::simulate_ordinal(subjects, trials, thresholds, coefficients, 0.5, seed);
}

TEST(OrdinalFit, MatchesOrdinalClmPointEstimates) {
  if (!eti::test::r_packages_available({"ordinal"})) GTEST_SKIP() << "Rscript or R package 'ordinal' missing";
  for (int levels : {3, 5}) {
    Eigen::VectorXd thresholds(levels - 1), coefficients(3);
    for (int j = 0; j < levels - 1; ++j) thresholds[j] = -1.5 + 3.0 * j / (levels - 2);
    coefficients << 0.9, -0.6, 0.3;
    const auto sim = eti::scoring::simulate_ordinal(20, 6, thresholds, coefficients, 0.5, 7 + levels);
    const OrdinalFit fit = fit_ordinal(sim.x, sim.category, levels, sim.cluster);
    eti::test::TempDir dir;
    eti::test::write_design_csv(dir / "d.csv", sim.x, sim.category, sim.cluster);
    std::ofstream(dir / "fit.R") << fmt::format(
        "suppressMessages(library(ordinal))\n"
        "d <- read.csv('{}'); d$y <- factor(d$y, ordered = TRUE)\n"
        "m <- clm(y ~ x1 + x2 + x3, data = d, control = clm.control(gradTol = 1e-12, relTol = 1e-14, maxIter = 200))\n"
        "cat(sprintf('%.17g', c(m$alpha, m$beta)), '\\n')\n",
        (dir / "d.csv").string());
    const std::vector<double> r = eti::test::parse_numbers(eti::test::run_r_script(dir / "fit.R"));
    ASSERT_EQ(r.size(), static_cast<std::size_t>(levels - 1 + 3));
    for (int j = 0; j < levels - 1; ++j) EXPECT_NEAR(fit.thresholds[j], r[j], 1e-6 * std::fabs(r[j])) << j;
    // R writes theta_j - beta'x, so our b = -beta.
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(fit.coefficients[k], -r[levels - 1 + k], 1e-6 * std::fabs(r[levels - 1 + k])) << k;
  }
}

// Log-probability of category c for one observation, as a direct formula (no shared code with the fitter).
double log_category_probability(const Eigen::VectorXd& theta, int levels, const Eigen::RowVectorXd& x, int c) {
  auto cdf = [](double z) { return 1 / (1 + std::exp(-z)); };
  const double eta = x.dot(theta.tail(x.size()));
  const double hi = c < levels - 1 ? cdf(theta[c] + eta) : 1.0;
  const double lo = c > 0 ? cdf(theta[c - 1] + eta) : 0.0;
  return std::log(hi - lo);
}

TEST(OrdinalFit, RobustSandwichMatchesNumericalScoresAndInformation) {
  const auto sim = three_level_sample(11);
  const int levels = 3;
  const OrdinalFit fit = fit_ordinal(sim.x, sim.category, levels, sim.cluster);
  const Eigen::VectorXd theta = fit.parameters();
  const Eigen::Index q = theta.size();
  const double h = 1e-6;
  // Central-difference gradients of log P(Y=c) for every observation and category.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(q, q);
  Eigen::MatrixXd cluster_scores = Eigen::MatrixXd::Zero(20, q);
  for (Eigen::Index i = 0; i < sim.x.rows(); ++i) {
    const Eigen::RowVectorXd xi = sim.x.row(i);
    for (int c = 0; c < levels; ++c) {
      Eigen::VectorXd grad(q);
      for (Eigen::Index k = 0; k < q; ++k) {
        Eigen::VectorXd up = theta, down = theta;
        up[k] += h;
        down[k] -= h;
        grad[k] =
            (log_category_probability(up, levels, xi, c) - log_category_probability(down, levels, xi, c)) / (2 * h);
      }
      const double prob = std::exp(log_category_probability(theta, levels, xi, c));
      a += prob * grad * grad.transpose();  // expected information = E[s s']
      if (c == sim.category[static_cast<std::size_t>(i)])
        cluster_scores.row(sim.cluster[static_cast<std::size_t>(i)]) += grad.transpose();
    }
  }
  const Eigen::MatrixXd a_inv = a.inverse();
  const Eigen::MatrixXd sandwich = a_inv * (cluster_scores.transpose() * cluster_scores) * a_inv;
  for (Eigen::Index k = 0; k < q; ++k) {
    EXPECT_NEAR(std::sqrt(fit.robust_covariance(k, k)), std::sqrt(sandwich(k, k)), 1e-6 * std::sqrt(sandwich(k, k)))
        << k;
    EXPECT_NEAR(std::sqrt(fit.model_covariance(k, k)), std::sqrt(a_inv(k, k)), 1e-6 * std::sqrt(a_inv(k, k))) << k;
  }
  // The summed scores vanish at the MLE.
  EXPECT_LT(cluster_scores.colwise().sum().cwiseAbs().maxCoeff(), 1e-6);
}

TEST(OrdinalFit, Cr1IsCr0TimesTheSmallSampleFactor) {
  const auto sim = three_level_sample(12);
  eti::scoring::FitOptions options;
  const OrdinalFit cr0 = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  options.covariance = eti::scoring::Covariance::cr1;
  const OrdinalFit cr1 = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  const double n = 120, g = 20, q = 5;
  const double factor = g / (g - 1) * (n - 1) / (n - q);
  EXPECT_NEAR(cr1.robust_covariance(3, 3), factor * cr0.robust_covariance(3, 3), 1e-12);
}

// Plain R matrix algebra on ordinal::clm's estimates: per-row scores of log P(Y = c), the expected information,
// the subject-summed score outer products, the CR1 factor and two-sided t p-values with G-1 df; then CR2 from
// each subject's whitened category-indicator residuals and its leverage block H = D A^-1 D'.
constexpr const char* kSmallSamplePeer = R"(suppressMessages(library(ordinal))
d <- read.csv('%s'); d$y <- factor(d$y, ordered = TRUE)
m <- clm(y ~ x1 + x2 + x3, data = d, control = clm.control(gradTol = 1e-12, relTol = 1e-14, maxIter = 200))
alpha <- m$alpha; b <- -m$beta
X <- as.matrix(d[, c('x1', 'x2', 'x3')]); y <- as.integer(d$y); g <- d$g
K <- length(alpha) + 1; n <- nrow(X); q <- K - 1 + ncol(X); G <- length(unique(g))
eta <- as.vector(X %*% b)
cdf <- function(j) if (j < 1) rep(0, n) else if (j > K - 1) rep(1, n) else plogis(alpha[j] + eta)
den <- function(j) if (j < 1 || j > K - 1) rep(0, n) else dlogis(alpha[j] + eta)
A <- matrix(0, q, q); U <- matrix(0, n, q)
for (c in 1:K) {
  p <- cdf(c) - cdf(c - 1); s <- matrix(0, n, q)
  if (c <= K - 1) s[, c] <- den(c) / p
  if (c >= 2) s[, c - 1] <- -den(c - 1) / p
  s[, K:q] <- ((den(c) - den(c - 1)) / p) * X
  A <- A + crossprod(s * sqrt(p)); U[y == c, ] <- s[y == c, ]
}
Ainv <- solve(A); V <- Ainv %*% crossprod(rowsum(U, g)) %*% Ainv * G / (G - 1) * (n - 1) / (n - q)
est <- c(alpha, b); se <- sqrt(diag(V))
cat(sprintf('%.17g', c(est, se, 2 * pt(-abs(est / se), G - 1))), '\n')
isqrt <- function(M) { e <- eigen(M, symmetric = TRUE); e$vectors %*% diag(1 / sqrt(e$values), nrow(M)) %*% t(e$vectors) }
meat <- matrix(0, q, q)
for (h in unique(g)) {
  Dw <- NULL; ew <- NULL
  for (i in which(g == h)) {
    D <- matrix(0, K - 1, q); mu <- numeric(K - 1)
    for (c in 1:(K - 1)) {
      mu[c] <- cdf(c)[i] - cdf(c - 1)[i]
      D[c, c] <- den(c)[i]
      if (c > 1) D[c, c - 1] <- -den(c - 1)[i]
      D[c, K:q] <- (den(c)[i] - den(c - 1)[i]) * X[i, ]
    }
    W <- isqrt(diag(mu, K - 1) - tcrossprod(mu))
    Dw <- rbind(Dw, W %*% D); ew <- c(ew, W %*% ((y[i] == 1:(K - 1)) - mu))
  }
  s <- t(Dw) %*% isqrt(diag(nrow(Dw)) - Dw %*% Ainv %*% t(Dw)) %*% ew
  meat <- meat + tcrossprod(s)
}
cat(sprintf('%.17g', sqrt(diag(Ainv %*% meat %*% Ainv))), '\n')
)";

TEST(OrdinalFit, SmallSampleCorrectionsMatchRMatrixAlgebra) {
  if (!eti::test::r_packages_available({"ordinal"})) GTEST_SKIP() << "Rscript or R package 'ordinal' missing";
  const auto sim = three_level_sample(21, 8, 10);  // 8 subjects: the small-sample case
  eti::scoring::FitOptions options;
  options.covariance = eti::scoring::Covariance::cr1;
  options.reference = eti::scoring::Reference::t;
  const OrdinalFit fit = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  EXPECT_EQ(fit.reference_df, 7);
  EXPECT_EQ(fit.reference_name(), "t(7)");
  eti::test::TempDir dir;
  eti::test::write_design_csv(dir / "d.csv", sim.x, sim.category, sim.cluster);
  std::string script = kSmallSamplePeer;
  script.replace(script.find("%s"), 2, (dir / "d.csv").string());
  std::ofstream(dir / "peer.R") << script;
  const std::vector<double> r = eti::test::parse_numbers(eti::test::run_r_script(dir / "peer.R"));
  ASSERT_EQ(r.size(), 20u);
  const Eigen::VectorXd estimate = fit.parameters();
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(estimate[k], r[k], 1e-6 * std::fabs(r[k])) << k;
    EXPECT_NEAR(std::sqrt(fit.robust_covariance(k, k)), r[5 + k], 1e-6 * r[5 + k]) << k;
    const double p = k < 2 ? fit.threshold_p(k) : fit.coefficient_p(k - 2);
    EXPECT_NEAR(p, r[10 + k], 1e-6 * r[10 + k] + 1e-12) << k;
  }
  // The t(7) reference is more cautious than the normal one for the same statistic.
  options.reference = eti::scoring::Reference::normal;
  const OrdinalFit normal = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  for (int k = 0; k < 3; ++k) EXPECT_GT(fit.coefficient_p(k), normal.coefficient_p(k)) << k;
  options.covariance = eti::scoring::Covariance::cr2;
  const OrdinalFit cr2 = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(std::sqrt(cr2.robust_covariance(k, k)), r[15 + k], 1e-6 * r[15 + k]) << k;
}

TEST(OrdinalFit, Cr2InflatesEveryVarianceModestly) {
  const auto sim = three_level_sample(13);
  eti::scoring::FitOptions options;
  const OrdinalFit cr0 = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  options.covariance = eti::scoring::Covariance::cr2;
  const OrdinalFit cr2 = fit_ordinal(sim.x, sim.category, 3, sim.cluster, options);
  for (int k = 0; k < 3; ++k) {
    // Bias reduction inflates every variance, by roughly the 1/(1 - leverage) of a cluster (~ 1 + q/G).
    EXPECT_GT(cr2.coefficient_se(k), cr0.coefficient_se(k));
    EXPECT_LT(cr2.coefficient_se(k), 1.5 * cr0.coefficient_se(k));
  }
}

TEST(OrdinalFit, RecoversKnownParametersWithNominalCoverage) {
  // 200 fits of 200 trials (40 subjects x 5 trials, subject effects so clustering matters).
  Eigen::VectorXd thresholds(2), coefficients(2);
  thresholds << -0.7, 1.1;
  coefficients << 0.8, -0.5;
  const int repetitions = 200;
  int covered = 0, total = 0;
  for (int rep = 0; rep < repetitions; ++rep) {
    const auto sim = eti::scoring::simulate_ordinal(40, 5, thresholds, coefficients, 0.0, 1000 + rep);
    const OrdinalFit fit = fit_ordinal(sim.x, sim.category, 3, sim.cluster);
    const Eigen::VectorXd truth = (Eigen::VectorXd(4) << thresholds, coefficients).finished();
    const Eigen::VectorXd estimate = fit.parameters();
    for (int k = 0; k < 4; ++k) {
      const double se = std::sqrt(fit.robust_covariance(k, k));
      if (rep == 0) {
        EXPECT_LT(std::fabs(estimate[k] - truth[k]), 3 * se) << k;
      }
      covered += std::fabs(estimate[k] - truth[k]) <= 1.959964 * se;
      ++total;
    }
  }
  const double coverage = static_cast<double>(covered) / total;
  // 800 intervals: binomial sd of the coverage ~0.8 %; CR0 runs slightly liberal with 40 clusters.
  EXPECT_GT(coverage, 0.91);
  EXPECT_LT(coverage, 0.98);
}

TEST(OrdinalFit, FailsExplicitlyOnBadDesigns) {
  const auto sim = three_level_sample(14);
  Eigen::MatrixXd constant = sim.x;
  constant.col(1).setConstant(2.5);
  EXPECT_THROW(fit_ordinal(constant, sim.category, 3, sim.cluster), FitError);
  Eigen::MatrixXd duplicated(sim.x.rows(), 4);
  duplicated << sim.x, sim.x.col(0);
  EXPECT_THROW(fit_ordinal(duplicated, sim.category, 3, sim.cluster), FitError);
  // Complete separation: x perfectly orders the categories.
  Eigen::MatrixXd separated(sim.x.rows(), 1);
  for (Eigen::Index i = 0; i < separated.rows(); ++i)
    separated(i, 0) = -sim.category[static_cast<std::size_t>(i)] + 0.1 * (i % 3);
  EXPECT_THROW(fit_ordinal(separated, sim.category, 3, sim.cluster), FitError);
  Eigen::MatrixXd with_nan = sim.x;
  with_nan(3, 0) = std::nan("");
  EXPECT_THROW(fit_ordinal(with_nan, sim.category, 3, sim.cluster), FitError);
  std::vector<int> two_levels = sim.category;
  for (int& c : two_levels) c = std::min(c, 1);
  EXPECT_THROW(fit_ordinal(sim.x, two_levels, 3, sim.cluster), FitError);  // level 3 unobserved
}
}  // namespace

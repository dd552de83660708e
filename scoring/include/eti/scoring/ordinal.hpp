#pragma once
// Cumulative-logit proportional-odds model, logit P(Y <= j) = b0_j + b'x (j = 1..K-1; a positive b pushes toward
// lower categories), fitted by maximum likelihood, which is the multinomial GEE under an independence working
// correlation; covariance by the cluster-robust sandwich A^-1 B A^-1 (A the expected information, B the sum over
// clusters of the outer products of the summed scores).
#include <Eigen/Dense>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "eti/common/error.hpp"

namespace eti::scoring {

/// A fit that cannot be trusted (singular information, failed step halving, non-convergence, non-finite
/// values, constant columns). Always thrown instead of returning a garbage coefficient.
class FitError : public Error {
 public:
  using Error::Error;
};

/// Sandwich flavours. CR0: no small-sample factor. CR1: G/(G-1) * (N-1)/(N-q). CR2: Bell-McCaffrey bias-reduced
/// (each cluster's working residuals premultiplied by (I - H_gg)^(-1/2)).
enum class Covariance { cr0, cr1, cr2 };
std::string_view covariance_name(Covariance covariance);
Covariance parse_covariance(std::string_view text);  // "CR0", "CR1", "CR2" (case-insensitive)

/// Reference distribution of the robust Wald statistic of one parameter. normal: chi-square with 1 df. t: Student t
/// with G-1 df (G clusters), i.e. F(1, G-1); with CR1 it is Stata's small-sample convention.
enum class Reference { normal, t };
Reference parse_reference(std::string_view text);  // "normal" or "t" (case-insensitive)

struct FitOptions {
  Covariance covariance = Covariance::cr0;
  Reference reference = Reference::normal;
  bool compute_covariance = true;  // false for CV refits where only the point estimates matter
  int max_iterations = 50;         // Newton converges in well under 15 from these starts
  double step_tolerance = 1e-9;    // largest Newton step on the standardized scale at convergence
  /// Optional warm start on the original scale: thresholds (K-1) then coefficients (p).
  const Eigen::VectorXd* start = nullptr;
  /// Column names for messages (optional).
  const std::vector<std::string>* column_names = nullptr;
};

struct OrdinalFit {
  int levels = 0;
  Eigen::VectorXd thresholds;    // b0_1 < ... < b0_{K-1}
  Eigen::VectorXd coefficients;  // b
  /// Covariances of (thresholds, coefficients) in that order; empty when not requested.
  Eigen::MatrixXd robust_covariance;
  Eigen::MatrixXd model_covariance;  // inverse expected information (naive)
  double log_likelihood = 0;
  int iterations = 0;
  Covariance covariance = Covariance::cr0;
  int reference_df = 0;  // 0: chi-square(1) p-values; otherwise t with this many df (G-1)

  int parameter_count() const { return static_cast<int>(thresholds.size() + coefficients.size()); }
  double threshold_se(int j) const;
  double coefficient_se(int k) const;
  double coefficient_chi2(int k) const;  // robust Wald chi-square (1 df)
  double coefficient_p(int k) const;     // from the reference distribution
  std::string reference_name() const;    // "normal" or "t(df)"
  double threshold_p(int j) const;
  Eigen::VectorXd parameters() const;  // thresholds then coefficients
};

/// Fits the model. x: n x p (p may be 0), category: 0..levels-1 with every level observed, cluster: 0..G-1.
OrdinalFit fit_ordinal(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                       const std::vector<int>& cluster, const FitOptions& options = {});

/// One leave-one-cluster-out refit: the estimate on the other clusters, or why there is none.
struct ClusterRefit {
  std::optional<Eigen::VectorXd> parameters;  // original scale, thresholds then coefficients
  bool levels_missing = false;                // the other clusters lack a level (the caller refits on those present)
  std::string failure;                        // why the refit failed; empty on success or when levels are missing
  bool free_step = false;                     // the accepted one-step estimate (see leave_one_cluster_out)
};

/// Decides whether an approximate fold estimate (original scale) may stand in for the exact one: true when nothing
/// computed from it can change if every cumulative logit of the held-out cluster's rows moves by up to
/// `logit_error`. Called concurrently for different clusters.
using FoldCheck = std::function<bool(int cluster, const Eigen::VectorXd& parameters, double logit_error)>;

/// Below this many trials the fitting loops run on one thread: handing work to a second thread (and waiting for it
/// on a busy machine) costs more than the work. Results do not depend on the number of threads.
inline constexpr Eigen::Index kMinParallelTrials = 2000;

/// Free steps whose logit error bound exceeds this are never offered to a FoldCheck.
inline constexpr double kMaxFreeStepLogitError = 1e-3;

/// Leave-one-cluster-out refits: for each cluster g, the maximum-likelihood estimate on the other clusters,
/// started from `full_fit` (the fit on all rows). A failed fold carries its reason; throws FitError only when the
/// full-data problem itself is invalid (an unobserved level, a constant column).
///
/// With `accept_free_step`, each fold first takes one Newton step from the full estimate, whose gradient and
/// information are the full ones minus the cluster's share (no pass over the other clusters). Its error is
/// C |step|^2; C is measured on the 8 folds with the largest steps (exact refits, times a safety factor of 10,
/// at least 1). The step stands when the check accepts it with that bound; every other fold is refitted exactly.
std::vector<ClusterRefit> leave_one_cluster_out(const Eigen::MatrixXd& x, const std::vector<int>& category, int levels,
                                                const std::vector<int>& cluster, const OrdinalFit& full_fit,
                                                const FoldCheck& accept_free_step = nullptr);

/// Category probabilities P(Y = c), c = 0..K-1, for one linear predictor b'x.
void category_probabilities(const Eigen::VectorXd& thresholds, double linear_predictor, double* probabilities);

/// Index of the largest probability; ties within `tie_tolerance` go to the lowest category.
int most_probable(const double* probabilities, int levels, double tie_tolerance = 1e-7);

/// Upper tail of the chi-square distribution (GSL).
double chi2_upper_tail(double chi2, double df);
}  // namespace eti::scoring

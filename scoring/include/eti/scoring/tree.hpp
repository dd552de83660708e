#pragma once
// A CART classification tree following rpart's conventions (method "class", Gini splitting, priors equal to the
// observed class frequencies, unit losses, no surrogates): cut points at midpoints between adjacent distinct
// values, each child at least `minbucket` trials, nodes with fewer than `minsplit` trials not split, depth at most
// `max_depth`, and rpart's cost-complexity rule (a split is kept only if it lowers the misclassification risk by
// more than cp times the root risk, counted over the splits it carries). Ties: the first column, then the first
// cut.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace eti::scoring {

struct TreeOptions {
  int max_depth = 3;
  int minsplit = 20;
  int minbucket = 7;
  double cp = 0.01;
};

struct TreeNode {
  int number = 1;  // rpart numbering: root 1, children 2n and 2n+1
  int depth = 0;
  int trials = 0;
  std::vector<int> class_counts;
  int predicted = 0;  // class with the most trials (lowest on ties)
  double risk = 0;    // misclassified trials
  bool leaf = true;
  int feature = -1;           // split column
  double cut = 0;             // split point (midpoint)
  bool left_is_below = true;  // rpart's direction: does the left child take x < cut?
  int left = -1, right = -1;  // child indices in ClassificationTree::nodes
  double improvement = 0;     // Gini improvement (weighted by trial count)
};

struct ClassificationTree {
  std::vector<TreeNode> nodes;  // nodes[0] is the root
  std::vector<std::string> feature_names;
  std::vector<int> class_scores;  // the score of each class (for printing)

  /// Distinct cut points used for each feature (sorted ascending); empty for features not in the tree.
  std::vector<std::vector<double>> breakpoints() const;
  /// rpart-like text rendering ("node), split, n, loss, yval (yprob)").
  std::string to_text() const;
};

/// Grows the tree of `category` (0..classes-1) on the columns of x.
ClassificationTree grow_tree(const Eigen::MatrixXd& x, const std::vector<int>& category, int classes,
                             const std::vector<std::string>& feature_names, const TreeOptions& options);
}  // namespace eti::scoring

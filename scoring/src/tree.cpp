#include "eti/scoring/tree.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "eti/common/error.hpp"

namespace eti::scoring {
namespace {
using Eigen::Index;

struct Grower {
  const Eigen::MatrixXd& x;
  const std::vector<int>& category;
  int classes;
  TreeOptions options;
  double alpha = 0;                      // cp * root risk
  int max_node = 0;                      // nodes numbered above this are not split (depth limit)
  std::vector<std::vector<int>> sorted;  // per feature: all trial indices sorted by value (stable)
  std::vector<TreeNode> nodes;

  void evaluate(TreeNode& node, const std::vector<int>& members) const {
    node.trials = static_cast<int>(members.size());
    node.class_counts.assign(static_cast<std::size_t>(classes), 0);
    for (int i : members) ++node.class_counts[static_cast<std::size_t>(category[static_cast<std::size_t>(i)])];
    node.predicted = 0;
    for (int c = 1; c < classes; ++c)
      if (node.class_counts[static_cast<std::size_t>(c)] > node.class_counts[static_cast<std::size_t>(node.predicted)])
        node.predicted = c;
    node.risk = node.trials - node.class_counts[static_cast<std::size_t>(node.predicted)];
  }

  // rpart's gini(): the best split of one feature over the node's trials, sorted by value.
  struct Split {
    double improvement = 0;
    double cut = 0;
    bool left_is_below = true;
  };
  Split best_split(int feature, const std::vector<char>& in_node, int node_trials) const {
    std::vector<double> xs;
    std::vector<int> ys;
    xs.reserve(static_cast<std::size_t>(node_trials));
    for (int i : sorted[static_cast<std::size_t>(feature)])
      if (in_node[static_cast<std::size_t>(i)]) {
        xs.push_back(x(i, feature));
        ys.push_back(category[static_cast<std::size_t>(i)]);
      }
    Split split;
    const int n = static_cast<int>(xs.size());
    if (n == 0 || xs.front() == xs.back()) return split;
    std::vector<double> left(static_cast<std::size_t>(classes), 0), right(static_cast<std::size_t>(classes), 0);
    for (int y : ys) right[static_cast<std::size_t>(y)] += 1;
    auto impurity = [](double p) { return 1 - p * p; };
    double right_weight = n, left_weight = 0;
    double total = 0;
    for (int c = 0; c < classes; ++c)
      total += right_weight * impurity(right[static_cast<std::size_t>(c)] / right_weight);
    double best = total;
    int where = -1;
    const int edge = options.minbucket;
    int right_count = n, left_count = 0;
    for (int i = 0; right_count > edge; ++i) {
      const int y = ys[static_cast<std::size_t>(i)];
      right_weight -= 1;
      left_weight += 1;
      --right_count;
      ++left_count;
      right[static_cast<std::size_t>(y)] -= 1;
      left[static_cast<std::size_t>(y)] += 1;
      if (xs[static_cast<std::size_t>(i) + 1] != xs[static_cast<std::size_t>(i)] && left_count >= edge) {
        double temp = 0, left_mean = 0, right_mean = 0;
        for (int c = 0; c < classes; ++c) {
          double p = left[static_cast<std::size_t>(c)] / left_weight;
          temp += left_weight * impurity(p);
          left_mean += p * c;
          p = right[static_cast<std::size_t>(c)] / right_weight;
          temp += right_weight * impurity(p);
          right_mean += p * c;
        }
        if (temp < best) {
          best = temp;
          where = i;
          split.left_is_below = left_mean < right_mean;
        }
      }
    }
    split.improvement = total - best;
    if (where >= 0 && split.improvement > 0)
      split.cut = (xs[static_cast<std::size_t>(where)] + xs[static_cast<std::size_t>(where) + 1]) / 2;
    else
      split.improvement = 0;
    return split;
  }

  // The feature and cut with the largest improvement over the node's trials (feature -1: none improves).
  struct ChosenSplit {
    int feature = -1;
    Split split;
  };
  ChosenSplit choose_split(const std::vector<int>& members, int node_trials) const {
    std::vector<char> in_node(category.size(), 0);
    for (int i : members) in_node[static_cast<std::size_t>(i)] = 1;
    ChosenSplit best;
    for (Index f = 0; f < x.cols(); ++f) {
      const Split s = best_split(static_cast<int>(f), in_node, node_trials);
      if (s.improvement > 0 && (best.feature < 0 || s.improvement > best.split.improvement)) {
        best.split = s;
        best.feature = static_cast<int>(f);
      }
    }
    return best;
  }

  // Makes the node internal with the chosen split and adds its children; returns their indices.
  std::pair<int, int> split_node(int index, const ChosenSplit& chosen, const std::vector<int>& left_members,
                                 const std::vector<int>& right_members) {
    TreeNode& self = nodes[static_cast<std::size_t>(index)];
    self.leaf = false;
    self.feature = chosen.feature;
    self.cut = chosen.split.cut;
    self.left_is_below = chosen.split.left_is_below;
    self.improvement = chosen.split.improvement;
    const int number = self.number, depth = self.depth;
    const int left = add_node(2 * number, depth + 1, left_members);  // invalidates `self`
    const int right = add_node(2 * number + 1, depth + 1, right_members);
    nodes[static_cast<std::size_t>(index)].left = left;
    nodes[static_cast<std::size_t>(index)].right = right;
    return {left, right};
  }

  int make_leaf(int index, double* subtree_risk) {
    TreeNode& me = nodes[static_cast<std::size_t>(index)];
    me.leaf = true;
    me.left = me.right = -1;
    *subtree_risk = me.risk;
    return 0;
  }

  // The subtree risks and split counts of a node's two children.
  struct ChildCosts {
    double left_risk = 0, right_risk = 0;
    int left_split = 0, right_split = 0;
  };

  // Grows both children, bounding each one's complexity as rpart does (the right's by what the left achieved).
  ChildCosts grow_children(std::pair<int, int> children, const std::vector<int>& left_members,
                           const std::vector<int>& right_members, double tempcp, double my_risk, double my_bound) {
    const auto [left, right] = children;
    ChildCosts c;
    complexity_[static_cast<std::size_t>(left)] = tempcp - alpha;
    c.left_split = partition(left, left_members, &c.left_risk);
    tempcp = (my_risk - c.left_risk) / (c.left_split + 1);
    const double tempcp2 = my_risk - nodes[static_cast<std::size_t>(left)].risk;
    if (tempcp < tempcp2) tempcp = tempcp2;
    if (tempcp > my_bound) tempcp = my_bound;
    complexity_[static_cast<std::size_t>(right)] = tempcp - alpha;
    c.right_split = partition(right, right_members, &c.right_risk);
    return c;
  }

  // rpart: in the parent's cost, a child subtree that does not pay for itself at the parent's complexity counts as
  // a leaf (the cheaper child first).
  void collapse_unpaid_children(std::pair<int, int> children, double my_risk, ChildCosts& c) const {
    const auto [left, right] = children;
    const double left_cp = complexity_[static_cast<std::size_t>(left)];
    const double right_cp = complexity_[static_cast<std::size_t>(right)];
    double tempcp = (my_risk - (c.left_risk + c.right_risk)) / (c.left_split + c.right_split + 1);
    if (right_cp > left_cp) {
      if (tempcp > left_cp) {
        c.left_risk = nodes[static_cast<std::size_t>(left)].risk;
        c.left_split = 0;
        tempcp = (my_risk - (c.left_risk + c.right_risk)) / (c.left_split + c.right_split + 1);
        if (tempcp > right_cp) {
          c.right_risk = nodes[static_cast<std::size_t>(right)].risk;
          c.right_split = 0;
        }
      }
    } else if (tempcp > right_cp) {
      c.right_split = 0;
      c.right_risk = nodes[static_cast<std::size_t>(right)].risk;
      tempcp = (my_risk - (c.left_risk + c.right_risk)) / (c.left_split + c.right_split + 1);
      if (tempcp > left_cp) {
        c.left_risk = nodes[static_cast<std::size_t>(left)].risk;
        c.left_split = 0;
      }
    }
  }

  // rpart's partition(): returns the number of splits kept below this node and its subtree risk.
  // The node's complexity bound (complexity_[index]) was set by its parent, as in rpart.
  int partition(int index, const std::vector<int>& members, double* subtree_risk) {
    const TreeNode& self = nodes[static_cast<std::size_t>(index)];
    double tempcp = self.risk;
    if (self.number > 1 && tempcp > complexity_[static_cast<std::size_t>(index)])
      tempcp = complexity_[static_cast<std::size_t>(index)];
    const ChosenSplit chosen = self.trials < options.minsplit || tempcp <= alpha || self.number > max_node
                                   ? ChosenSplit{}
                                   : choose_split(members, self.trials);
    if (chosen.feature < 0) {
      complexity_[static_cast<std::size_t>(index)] = alpha;
      return make_leaf(index, subtree_risk);
    }
    std::vector<int> left_members, right_members;
    for (int i : members) {
      const bool below = x(i, chosen.feature) < chosen.split.cut;
      (below == chosen.split.left_is_below ? left_members : right_members).push_back(i);
    }
    const double my_risk = self.risk;
    const std::pair<int, int> children = split_node(index, chosen, left_members, right_members);
    const double my_bound = complexity_[static_cast<std::size_t>(index)];
    ChildCosts costs = grow_children(children, left_members, right_members, tempcp, my_risk, my_bound);
    collapse_unpaid_children(children, my_risk, costs);
    const double my_cp = (my_risk - (costs.left_risk + costs.right_risk)) / (costs.left_split + costs.right_split + 1);
    complexity_[static_cast<std::size_t>(index)] = my_cp;
    if (my_cp <= alpha) {
      nodes[static_cast<std::size_t>(index)].feature = -1;
      return make_leaf(index, subtree_risk);  // children stay in `nodes` but are unlinked; compacted at the end
    }
    *subtree_risk = costs.left_risk + costs.right_risk;
    return costs.left_split + costs.right_split + 1;
  }

  int add_node(int number, int depth, const std::vector<int>& members) {
    TreeNode node;
    node.number = number;
    node.depth = depth;
    evaluate(node, members);
    nodes.push_back(node);
    complexity_.push_back(0);
    return static_cast<int>(nodes.size()) - 1;
  }

  std::vector<double> complexity_;
};

// Keeps only the nodes reachable from the root (collapsed subtrees are dropped), in preorder.
std::vector<TreeNode> compact(const std::vector<TreeNode>& all) {
  std::vector<TreeNode> out;
  auto visit = [&](auto&& self, int old) -> int {
    const int mine = static_cast<int>(out.size());
    out.push_back(all[static_cast<std::size_t>(old)]);
    if (!all[static_cast<std::size_t>(old)].leaf) {
      const int l = self(self, all[static_cast<std::size_t>(old)].left);
      const int r = self(self, all[static_cast<std::size_t>(old)].right);
      out[static_cast<std::size_t>(mine)].left = l;
      out[static_cast<std::size_t>(mine)].right = r;
    }
    return mine;
  };
  visit(visit, 0);
  return out;
}
}  // namespace

ClassificationTree grow_tree(const Eigen::MatrixXd& x, const std::vector<int>& category, int classes,
                             const std::vector<std::string>& feature_names, const TreeOptions& options) {
  if (options.max_depth < 1 || options.max_depth > 30) throw Error("--tree-depth must be 1..30");
  if (options.minsplit < 1 || options.minbucket < 1) throw Error("--minsplit and --minbucket must be at least 1");
  if (!(options.cp >= 0)) throw Error("--cp must be non-negative");
  Grower grower{x, category, classes, options, 0.0, 0, {}, {}, {}};
  grower.max_node = (1 << options.max_depth) - 1;
  grower.sorted.resize(static_cast<std::size_t>(x.cols()));
  for (Index f = 0; f < x.cols(); ++f) {
    auto& order = grower.sorted[static_cast<std::size_t>(f)];
    order.resize(static_cast<std::size_t>(x.rows()));
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return x(a, f) < x(b, f); });
  }
  std::vector<int> all(static_cast<std::size_t>(x.rows()));
  std::iota(all.begin(), all.end(), 0);
  grower.add_node(1, 0, all);
  grower.alpha = options.cp * grower.nodes[0].risk;
  grower.complexity_[0] = grower.nodes[0].risk;
  double risk = 0;
  grower.partition(0, all, &risk);
  ClassificationTree tree;
  tree.nodes = compact(grower.nodes);
  tree.feature_names = feature_names;
  for (int c = 0; c < classes; ++c) tree.class_scores.push_back(c + 1);
  return tree;
}

std::vector<std::vector<double>> ClassificationTree::breakpoints() const {
  std::vector<std::vector<double>> cuts(feature_names.size());
  for (const TreeNode& node : nodes)
    if (!node.leaf) cuts[static_cast<std::size_t>(node.feature)].push_back(node.cut);
  for (auto& c : cuts) {
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
  }
  return cuts;
}

std::string ClassificationTree::to_text() const {
  std::string text = "node), split, n, loss, yval, (yprob); * denotes terminal node\n";
  auto visit = [&](auto&& self, int index, const std::string& condition) -> void {
    const TreeNode& node = nodes[static_cast<std::size_t>(index)];
    std::string probs;
    for (int count : node.class_counts)
      probs += fmt::format("{}{:.3f}", probs.empty() ? "" : " ", static_cast<double>(count) / node.trials);
    text += fmt::format("{}{}) {} {} {} {} ({}){}\n", std::string(static_cast<std::size_t>(2 * node.depth), ' '),
                        node.number, condition, node.trials, static_cast<int>(node.risk),
                        class_scores[static_cast<std::size_t>(node.predicted)], probs, node.leaf ? " *" : "");
    if (node.leaf) return;
    const std::string& name = feature_names[static_cast<std::size_t>(node.feature)];
    const std::string below = fmt::format("{}< {:.6g}", name, node.cut);
    const std::string above = fmt::format("{}>={:.6g}", name, node.cut);
    self(self, node.left, node.left_is_below ? below : above);
    self(self, node.right, node.left_is_below ? above : below);
  };
  visit(visit, 0, "root");
  return text;
}
}  // namespace eti::scoring

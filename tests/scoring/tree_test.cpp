// The classification tree against R's rpart on the same data: same nodes, split variables and cut points.
#include "eti/scoring/tree.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "eti/scoring/simulate.hpp"
#include "r_peer.hpp"
#include "trial_log_fixture.hpp"

namespace {
struct Dataset {
  Eigen::MatrixXd x;
  std::vector<int> category;
  std::vector<int> cluster;
};

// Three informative columns (one integer-valued, so values tie) and one noise column.
Dataset make_dataset(int n, int classes, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  Dataset d;
  d.x.resize(n, 4);
  for (int i = 0; i < n; ++i) {
    d.x(i, 0) = 20 + 8 * normal(rng);
    d.x(i, 1) = std::round(2 + 1.5 * normal(rng));
    d.x(i, 2) = std::exp(normal(rng));
    d.x(i, 3) = normal(rng);
    const double eta = 0.25 * (d.x(i, 0) - 20) + 0.8 * (d.x(i, 1) - 2) + 1.5 * (d.x(i, 2) > 1.5) + 0.8 * normal(rng);
    int c = 0;
    for (int j = 1; j < classes; ++j)
      if (eta > -1.5 + 3.0 * (j - 1) / std::max(1, classes - 2)) c = j;
    d.category.push_back(c);
    d.cluster.push_back(i / 4);
  }
  return d;
}

TEST(ClassificationTree, MatchesRpartSplits) {
  if (!eti::test::r_packages_available({"rpart"})) GTEST_SKIP() << "Rscript or R package 'rpart' missing";
  eti::test::TempDir dir;
  struct Case {
    int n, classes;
    std::uint64_t seed;
    eti::scoring::TreeOptions options;
  };
  std::vector<Case> cases = {{81, 3, 1, {}},
                             {120, 3, 2, {}},
                             {300, 3, 3, {}},
                             {60, 2, 4, {}},
                             {500, 5, 5, {}},
                             {200, 3, 6, {4, 10, 3, 0.0}},
                             {400, 4, 7, {2, 30, 10, 0.05}}};
  std::string script = "suppressMessages(library(rpart))\n";
  std::vector<std::string> expected;
  int total_inner = 0;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    const Dataset d = make_dataset(c.n, c.classes, c.seed);
    const std::string csv = (dir / fmt::format("d{}.csv", k)).string();
    eti::test::write_design_csv(csv, d.x, d.category, d.cluster);
    script += fmt::format(
        "d <- read.csv('{}'); d$g <- NULL; d$y <- factor(d$y)\n"
        "f <- rpart(y ~ ., data = d, method = 'class', control = rpart.control(maxdepth = {}, minsplit = {}, "
        "minbucket = {}, cp = {}, maxcompete = 0, maxsurrogate = 0, usesurrogate = 0, xval = 0))\n"
        "nodes <- as.integer(rownames(f$frame)); inner <- f$frame$var != '<leaf>'\n"
        "if (any(inner)) for (i in seq_len(sum(inner))) cat({}, nodes[inner][i], as.character(f$frame$var[inner][i]), "
        "sprintf('%.17g', f$splits[i, 'index']), '\\n')\n"
        "cat({}, 'nodes', length(nodes), '\\n')\n",
        csv, c.options.max_depth, c.options.minsplit, c.options.minbucket, c.options.cp, k, k);
    const eti::scoring::ClassificationTree tree =
        eti::scoring::grow_tree(d.x, d.category, c.classes, {"x1", "x2", "x3", "x4"}, c.options);
    int inner = 0;
    for (const auto& node : tree.nodes) {
      if (node.leaf) continue;
      ++inner;
      expected.push_back(fmt::format("{} {} {} {:.12g}", k, node.number,
                                     tree.feature_names[static_cast<std::size_t>(node.feature)], node.cut));
    }
    expected.push_back(fmt::format("{} nodes {}", k, tree.nodes.size()));
    total_inner += inner;
    if (k == 0) {
      EXPECT_GE(inner, 2) << "the first case should exercise more than one split";
    }
  }
  EXPECT_GE(total_inner, 15);  // the comparison covers many splits, not a few stumps
  std::ofstream(dir / "tree.R") << script;
  std::istringstream r_output(eti::test::run_r_script(dir / "tree.R"));
  std::vector<std::string> actual;
  std::string line;
  while (std::getline(r_output, line)) {
    std::istringstream in(line);
    std::string k, node, var, cut;
    in >> k >> node >> var;
    if (node == "nodes") {
      actual.push_back(fmt::format("{} nodes {}", k, var));
    } else {
      in >> cut;
      actual.push_back(fmt::format("{} {} {} {:.12g}", k, node, var, std::stod(cut)));
    }
  }
  EXPECT_EQ(actual, expected);
}

TEST(ClassificationTree, HonoursDepthBucketAndReportsBreakpoints) {
  const Dataset d = make_dataset(400, 3, 9);
  eti::scoring::TreeOptions options;
  options.max_depth = 2;
  options.minbucket = 25;
  options.minsplit = 50;
  options.cp = 0;
  const auto tree = eti::scoring::grow_tree(d.x, d.category, 3, {"x1", "x2", "x3", "x4"}, options);
  for (const auto& node : tree.nodes) {
    EXPECT_LE(node.depth, 2);
    EXPECT_GE(node.trials, 25);
    if (!node.leaf) {
      EXPECT_GE(node.trials, 50);
      const auto& l = tree.nodes[static_cast<std::size_t>(node.left)];
      const auto& r = tree.nodes[static_cast<std::size_t>(node.right)];
      EXPECT_EQ(l.trials + r.trials, node.trials);
    }
  }
  const auto cuts = tree.breakpoints();
  ASSERT_EQ(cuts.size(), 4u);
  EXPECT_FALSE(cuts[0].empty());  // the strongest feature is in the tree
  for (const auto& c : cuts)
    for (std::size_t i = 1; i < c.size(); ++i) EXPECT_LT(c[i - 1], c[i]);
}
}  // namespace

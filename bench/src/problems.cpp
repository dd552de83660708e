#include "eti/bench/cantilever.hpp"
#include "eti/bench/chain.hpp"
#include "eti/bench/cloth.hpp"
#include "eti/bench/fluid.hpp"
#include "eti/bench/pendulum.hpp"
#include "eti/bench/problem.hpp"
#include "eti/bench/soft_block.hpp"

namespace eti::bench {
std::vector<Problem> accuracy_problems() {
  std::vector<Problem> problems;
  for (const double ratio : {1.0, 100.0, 1000.0}) {
    ChainSpec spec;
    spec.tip_mass_ratio = ratio;
    problems.push_back(chain_problem(spec));
  }
  problems.push_back(cantilever_problem());
  problems.push_back(cloth_problem(1e-3));
  problems.push_back(cloth_problem(0.0));
  problems.push_back(soft_block_problem());
  problems.push_back(pendulum_problem());
  problems.push_back(hydrostatic_problem());
  problems.push_back(dam_break_problem());
  return problems;
}
}  // namespace eti::bench

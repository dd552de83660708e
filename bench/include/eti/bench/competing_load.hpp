#pragma once
// A bounded competing load for thread benchmarks: `processes` busy child processes that spin until the object is
// destroyed (and die with this process if it is killed first).
#include <sys/types.h>

#include <vector>

namespace eti::bench {
class CompetingLoad {
 public:
  explicit CompetingLoad(int processes);
  ~CompetingLoad();
  CompetingLoad(const CompetingLoad&) = delete;
  CompetingLoad& operator=(const CompetingLoad&) = delete;

 private:
  void stop();
  std::vector<pid_t> children_;
};
}  // namespace eti::bench

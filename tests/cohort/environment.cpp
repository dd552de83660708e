// Frees cairo's and fontconfig's process-wide caches once all tests ran (the report's charts draw text), so that
// LeakSanitizer in the asan suite reports only real leaks.
#include <gtest/gtest.h>

#include "eti/features/plot.hpp"

namespace {
class ReleasePlotCaches : public ::testing::Environment {
 public:
  void TearDown() override { eti::features::release_plot_caches(); }
};
const ::testing::Environment* const kEnvironment = ::testing::AddGlobalTestEnvironment(new ReleasePlotCaches);
}  // namespace

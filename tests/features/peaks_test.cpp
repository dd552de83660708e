#include "eti/features/peaks.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "python_peer.hpp"
#include "trial_log_fixture.hpp"

namespace eti::features {
namespace {
std::vector<std::size_t> indices(const std::vector<Peak>& peaks) {
  std::vector<std::size_t> out;
  for (const Peak& p : peaks) out.push_back(p.index);
  return out;
}

TEST(Peaks, SineWithFourPeaksOfTenDegreesHasFourPeaks) {
  std::vector<double> x(1000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 10.0 * std::sin(2 * std::numbers::pi * 4.0 * i / x.size());
  const auto peaks = find_prominent_peaks(x, 5.0);
  ASSERT_EQ(peaks.size(), 4u);
  // Maxima at a quarter of each period. The first rises from the start sample (0 deg): prominence 10; the
  // others from the troughs at -10 deg: prominence 20.
  EXPECT_NEAR(static_cast<double>(peaks[0].index), 62.5, 0.5);
  EXPECT_NEAR(peaks[0].prominence, 10.0, 1e-3);
  EXPECT_EQ(peaks[0].left_base, 0u);
  EXPECT_NEAR(peaks[1].prominence, 20.0, 2e-3);  // sampled: each extreme is within 8e-4 of +-10
}

TEST(Peaks, NoiseBelowFiveDegreesHasNoPeaks) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> noise(0.0, 4.9);
  std::vector<double> x(2000);
  for (double& v : x) v = 30.0 + noise(rng);
  EXPECT_GT(local_maxima(x).size(), 500u);  // many maxima, none prominent enough
  EXPECT_EQ(find_prominent_peaks(x, 5.0).size(), 0u);
}

TEST(Peaks, PlateausEdgesAndTiesFollowSciPy) {
  // Flat top of 4 samples -> one peak at the midpoint rounded down (index 2 of [1..4] is (1+4)/2 = 2).
  const std::vector<double> plateau = {0, 6, 6, 6, 6, 0};
  EXPECT_EQ(indices(find_prominent_peaks(plateau, 5.0)), std::vector<std::size_t>{2});
  // Edges are never peaks; a plateau running into the end is not a peak.
  EXPECT_TRUE(find_prominent_peaks(std::vector<double>{9, 0, 0}, 0.0).empty());
  EXPECT_TRUE(find_prominent_peaks(std::vector<double>{0, 7, 7}, 0.0).empty());
  // Prominence uses the higher of the two bases: 10 - max(0, 4) = 6.
  const auto p = find_prominent_peaks(std::vector<double>{0, 10, 4, 12, 0}, 0.0);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p[0].prominence, 6.0);
  EXPECT_DOUBLE_EQ(p[1].prominence, 12.0);
  // Exactly 5 counts (>=); just below does not.
  EXPECT_EQ(find_prominent_peaks(std::vector<double>{0, 5, 0}, 5.0).size(), 1u);
  EXPECT_EQ(find_prominent_peaks(std::vector<double>{0, 4.999999, 0}, 5.0).size(), 0u);
}

constexpr const char* kFindPeaksPeer = R"(
import sys, numpy as np
from scipy.signal import find_peaks
for line in open(sys.argv[1]):
    x = np.array([float(v) for v in line.split()])
    peaks, _ = find_peaks(x, prominence=5)
    print(len(peaks), *peaks)
)";

TEST(Peaks, RandomSignalsMatchSciPyFindPeaks) {
  if (!test::python_peer_available()) GTEST_SKIP() << "/usr/bin/python3 lacks numpy/scipy/pywt";
  std::mt19937_64 rng(11);
  std::vector<std::vector<double>> signals;
  for (int s = 0; s < 60; ++s) {
    const std::size_t n = 20 + rng() % 3000;
    std::normal_distribution<double> step(0.0, 0.5 + (s % 5));
    std::vector<double> x(n);
    double v = 0;
    for (double& xi : x) xi = v += step(rng);
    if (s % 3 == 0)  // quantized: many plateaus and ties
      for (double& xi : x) xi = std::round(xi / 2.0) * 2.0;
    signals.push_back(x);
  }
  eti::test::TempDir dir;
  test::write_signals(dir / "signals.txt", signals);
  std::istringstream peer(test::run_python_peer(dir / "peer.py", kFindPeaksPeer, dir / "signals.txt"));
  std::size_t total = 0;
  for (const auto& x : signals) {
    std::size_t count = 0;
    ASSERT_TRUE(peer >> count) << "peer output ended early";
    std::vector<std::size_t> expected(count);
    for (auto& e : expected) peer >> e;
    const auto got = indices(find_prominent_peaks(x, 5.0));
    EXPECT_EQ(got.size(), count);
    EXPECT_EQ(got, expected);
    total += count;
  }
  EXPECT_GT(total, 100u);  // the signals really have prominent peaks
}
}  // namespace
}  // namespace eti::features

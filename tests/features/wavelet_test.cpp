#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "eti/common/error.hpp"
#include "eti/features/wavelet_denoise.hpp"
#include "python_peer.hpp"
#include "trial_log_fixture.hpp"

namespace eti::features {
namespace {
double rocking(const std::vector<double>& x, NoiseEstimate noise = NoiseEstimate::per_level) {
  return max_abs_residual(x, wavelet_denoise(x, {.daubechies_coefficients = 8, .noise = noise}).denoised);
}

TEST(Wavelet, SineOfAmplitudeAHasRockingA) {
  // Every detail level of a sine is non-sparse, so each level's MAD threshold removes it all; with a period that
  // divides 2^L the level-L approximation is the (zero) mean. Denoised = 0, residual = the sine: rocking = A.
  for (std::size_t period : {16u, 64u, 256u}) {
    std::vector<double> x(4096);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = 5.0 * std::sin(2 * std::numbers::pi * double(i) / double(period));
    EXPECT_NEAR(rocking(x), 5.0, 1e-9) << "period " << period;
    // The finest-level estimate sees a smooth sine as signal, not noise: almost nothing is removed.
    EXPECT_LT(rocking(x, NoiseEstimate::finest_level), period == 16 ? 0.5 : 0.01);
  }
}

TEST(Wavelet, StepHasZeroRockingWithTheFinestLevelNoiseEstimate) {
  // A step leaves almost every finest detail at zero, so sigma = lambda = 0 and the denoised curve is the step.
  std::vector<double> x(512, 10.0);
  for (std::size_t i = 200; i < x.size(); ++i) x[i] = 30.0;
  const DenoiseResult result = wavelet_denoise(x, {.daubechies_coefficients = 8, .noise = NoiseEstimate::finest_level});
  for (double lambda : result.level_thresholds) EXPECT_LT(lambda, 1e-12);  // 0 up to the transform's rounding
  EXPECT_LT(rocking(x, NoiseEstimate::finest_level), 1e-12);
  // Per level, the coarse levels (8..14 coefficients, most touched by the step) are thresholded: the step's
  // reposition counts as displacement. Its value is cross-checked against PyWavelets below.
  EXPECT_GT(rocking(x), 1.0);
  EXPECT_LT(rocking(x), 20.0);
}

TEST(Wavelet, AlternatingRockingOfAmplitudeAIsA) {
  // c + a(-1)^i lies in the finest detail band (Daubechies low-pass is 0 at Nyquist), every |d1| = sqrt(2) a is
  // below the universal threshold, so the denoised curve is c and the residual is +-a: rocking = a.
  const double a = 3.25;
  std::vector<double> x(1024);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 17.0 + (i % 2 ? -a : a);
  for (NoiseEstimate noise : {NoiseEstimate::per_level, NoiseEstimate::finest_level}) {
    const DenoiseResult result = wavelet_denoise(x, {.daubechies_coefficients = 8, .noise = noise});
    ASSERT_EQ(result.levels, 7u);  // floor(log2(1024 // 7)) = floor(log2(146))
    EXPECT_NEAR(result.level_thresholds[0], std::sqrt(2.0) * a / 0.6744897501960817 * std::sqrt(2 * std::log(1024.0)),
                1e-12);
    EXPECT_NEAR(max_abs_residual(x, result.denoised), a, 1e-12);
    for (double v : result.denoised) EXPECT_NEAR(v, 17.0, 1e-12);
  }
  EXPECT_LT(rocking(std::vector<double>(300, 42.0)), 1e-12);  // a constant does not rock
}

TEST(Wavelet, PaddingLevelsAndTooShortInput) {
  const std::vector<double> x(3600, 1.0);
  const DenoiseResult result = wavelet_denoise(x, {});
  EXPECT_EQ(result.padded_length, 4096u);
  EXPECT_EQ(result.levels, 9u);  // floor(log2(4096 // 7)) = floor(log2(585))
  EXPECT_THROW(wavelet_denoise(std::vector<double>(8, 1.0), {}), Error);
  EXPECT_THROW(wavelet_denoise(std::vector<double>{1, 2, 3, NAN, 5, 6, 7, 8, 9, 10}, {}), Error);
}

constexpr const char* kPywtPeer = R"(
import sys, numpy as np, pywt
for line in open(sys.argv[1]):
    x = np.array([float(v) for v in line.split()])
    n = len(x)
    m = max(1 << (n - 1).bit_length(), 16)
    xp = np.pad(x, (0, m - n), mode='symmetric')
    w = pywt.Wavelet('db4')
    level = pywt.dwt_max_level(m, w.dec_len)
    c = pywt.wavedec(xp, w, mode='periodization', level=level)
    universal = np.sqrt(2 * np.log(m))
    finest = np.median(np.abs(c[-1])) / 0.6744897501960817
    out = []
    for per_level in (True, False):
        t = [c[0]] + [pywt.threshold(d, (np.median(np.abs(d)) / 0.6744897501960817 if per_level else finest) * universal,
                                     'soft') for d in c[1:]]
        out.append(np.max(np.abs(x - pywt.waverec(t, w, mode='periodization')[:n])))
    print('%.17g %.17g' % tuple(out))
)";

TEST(Wavelet, RandomSignalsMatchPyWaveletsTo1e9) {
  if (!test::python_peer_available()) GTEST_SKIP() << "/usr/bin/python3 lacks numpy/scipy/pywt";
  std::mt19937_64 rng(5);
  std::vector<std::vector<double>> signals;
  for (int s = 0; s < 40; ++s) {
    const std::size_t n = 9 + rng() % 4000;  // powers of two, just above and below, tiny ones
    std::normal_distribution<double> noise(0.0, 0.2 + s % 4);
    std::vector<double> x(n);
    const double f = 0.001 + 0.01 * (s % 7);
    for (std::size_t i = 0; i < n; ++i) x[i] = 20.0 * std::sin(2 * std::numbers::pi * f * i) + noise(rng) + 0.01 * i;
    signals.push_back(x);
  }
  signals.push_back(std::vector<double>(1024, 0.0));
  for (std::size_t i = 0; i < 1024; ++i) signals.back()[i] = std::sin(0.3 * i) * 8;
  for (std::size_t n : {512u, 1000u, 3600u}) {  // steps
    signals.emplace_back(n, 10.0);
    for (std::size_t i = n / 3; i < n; ++i) signals.back()[i] = 30.0;
  }
  eti::test::TempDir dir;
  test::write_signals(dir / "signals.txt", signals);
  std::istringstream peer(test::run_python_peer(dir / "peer.py", kPywtPeer, dir / "signals.txt"));
  double largest_rocking = 0;
  for (const auto& x : signals) {
    double expected_per_level = 0, expected_finest = 0;
    ASSERT_TRUE(peer >> expected_per_level >> expected_finest) << "peer output ended early";
    EXPECT_NEAR(rocking(x), expected_per_level, 1e-9) << "n = " << x.size();
    EXPECT_NEAR(rocking(x, NoiseEstimate::finest_level), expected_finest, 1e-9) << "n = " << x.size();
    largest_rocking = std::max(largest_rocking, expected_per_level);
  }
  EXPECT_GT(largest_rocking, 1.0);  // nontrivial residuals were compared
}
}  // namespace
}  // namespace eti::features

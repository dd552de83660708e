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
double rocking(const std::vector<double>& x) { return max_abs_residual(x, wavelet_denoise(x, {}).denoised); }

TEST(Wavelet, StepHasZeroRocking) {
  // A step leaves almost every finest detail at zero, so the MAD noise estimate and the threshold are 0 and the
  // denoised curve is the step itself.
  std::vector<double> x(512, 10.0);
  for (std::size_t i = 200; i < x.size(); ++i) x[i] = 30.0;
  const DenoiseResult result = wavelet_denoise(x, {});
  EXPECT_LT(result.threshold, 1e-12);  // 0 up to the rounding of the transform
  EXPECT_LT(rocking(x), 1e-12);
}

TEST(Wavelet, AlternatingRockingOfAmplitudeAIsA) {
  // c + a(-1)^i lies in the finest detail band (Daubechies low-pass is 0 at Nyquist), every |d1| = sqrt(2) a is
  // below the universal threshold, so the denoised curve is c and the residual is +-a: rocking = a.
  const double a = 3.25;
  std::vector<double> x(1024);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 17.0 + (i % 2 ? -a : a);
  const DenoiseResult result = wavelet_denoise(x, {});
  EXPECT_NEAR(result.noise_sigma, std::sqrt(2.0) * a / 0.6744897501960817, 1e-12);
  EXPECT_EQ(result.levels, 7u);  // floor(log2(1024 // 7)) = floor(log2(146))
  EXPECT_NEAR(rocking(x), a, 1e-12);
  for (double v : result.denoised) EXPECT_NEAR(v, 17.0, 1e-12);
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
    sigma = np.median(np.abs(c[-1])) / 0.6744897501960817
    lam = sigma * np.sqrt(2 * np.log(m))
    c = [c[0]] + [pywt.threshold(d, lam, 'soft') for d in c[1:]]
    denoised = pywt.waverec(c, w, mode='periodization')[:n]
    print('%.17g %.17g' % (np.max(np.abs(x - denoised)), sigma))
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
  eti::test::TempDir dir;
  test::write_signals(dir / "signals.txt", signals);
  std::istringstream peer(test::run_python_peer(dir / "peer.py", kPywtPeer, dir / "signals.txt"));
  double largest_rocking = 0;
  for (const auto& x : signals) {
    double expected_rocking = 0, expected_sigma = 0;
    ASSERT_TRUE(peer >> expected_rocking >> expected_sigma) << "peer output ended early";
    const DenoiseResult result = wavelet_denoise(x, {});
    EXPECT_NEAR(max_abs_residual(x, result.denoised), expected_rocking, 1e-9) << "n = " << x.size();
    EXPECT_NEAR(result.noise_sigma, expected_sigma, 1e-9);
    largest_rocking = std::max(largest_rocking, expected_rocking);
  }
  EXPECT_GT(largest_rocking, 1.0);  // nontrivial residuals were compared
}
}  // namespace
}  // namespace eti::features

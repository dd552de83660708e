#include "eti/features/wavelet_denoise.hpp"

#include <fmt/format.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_wavelet.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "eti/common/error.hpp"

namespace eti::features {
namespace {
struct WaveletFree {
  void operator()(gsl_wavelet* w) const { gsl_wavelet_free(w); }
  void operator()(gsl_wavelet_workspace* w) const { gsl_wavelet_workspace_free(w); }
};

std::size_t next_power_of_two(std::size_t n) {
  std::size_t m = 1;
  while (m < n) m <<= 1;
  return m;
}

// pywt.dwt_max_level(data_len, filter_len): floor(log2(data_len // (filter_len - 1))).
std::size_t max_level(std::size_t length, std::size_t filter_length) {
  if (filter_length < 2 || length < filter_length - 1) return 0;
  std::size_t quotient = length / (filter_length - 1);
  std::size_t level = 0;
  while (quotient > 1) {
    quotient >>= 1;
    ++level;
  }
  return level;
}

double median_of_abs(std::span<const double> values) {
  std::vector<double> magnitudes(values.size());
  std::transform(values.begin(), values.end(), magnitudes.begin(), [](double v) { return std::fabs(v); });
  const std::size_t half = magnitudes.size() / 2;
  std::nth_element(magnitudes.begin(), magnitudes.begin() + half, magnitudes.end());
  const double upper = magnitudes[half];
  if (magnitudes.size() % 2 == 1) return upper;
  const double lower = *std::max_element(magnitudes.begin(), magnitudes.begin() + half);
  return 0.5 * (lower + upper);
}

double soft(double value, double threshold) {
  const double shrunk = std::fabs(value) - threshold;
  return shrunk > 0 ? std::copysign(shrunk, value) : 0.0;
}
}  // namespace

std::size_t minimum_denoise_length(const WaveletDenoising& params) { return params.daubechies_coefficients + 1; }

DenoiseResult wavelet_denoise(std::span<const double> x, const WaveletDenoising& params) {
  const std::size_t k = params.daubechies_coefficients;
  if (k < 4 || k > 20 || k % 2 != 0)
    throw Error(fmt::format("wavelet: Daubechies filter length {} is not one of 4, 6, ..., 20", k));
  const std::size_t n = x.size();
  if (n < minimum_denoise_length(params))
    throw Error(fmt::format("wavelet: {} samples are too few (need at least {})", n, minimum_denoise_length(params)));
  for (double v : x)
    if (!std::isfinite(v)) throw Error("wavelet: signal is not finite");

  DenoiseResult result;
  const std::size_t m = std::max(next_power_of_two(n), 2 * k);
  result.padded_length = m;
  result.levels = max_level(m, k);

  // numpy 'symmetric' right pad: periodic extension of [x, reversed(x)].
  std::vector<double> padded(m);
  for (std::size_t i = 0; i < m; ++i) {
    const std::size_t j = i % (2 * n);
    padded[i] = j < n ? x[j] : x[2 * n - 1 - j];
  }
  // Shift left by k/2 - 1 so GSL's filter anchoring equals pywt's periodization (see the header).
  const std::size_t shift = k / 2 - 1;
  std::vector<double> data(m);
  for (std::size_t i = 0; i < m; ++i) data[i] = padded[(i + shift) % m];

  gsl_set_error_handler_off();
  std::unique_ptr<gsl_wavelet, WaveletFree> wavelet(gsl_wavelet_alloc(gsl_wavelet_daubechies, k));
  std::unique_ptr<gsl_wavelet_workspace, WaveletFree> workspace(gsl_wavelet_workspace_alloc(m));
  if (!wavelet || !workspace) throw Error("wavelet: cannot allocate the GSL wavelet");
  if (gsl_wavelet_transform_forward(wavelet.get(), data.data(), 1, m, workspace.get()) != GSL_SUCCESS)
    throw Error("wavelet: GSL forward transform failed");

  // GSL layout after the full transform: [s, d(coarsest, 1 value), d(2 values), ..., d(finest, m/2 values)];
  // detail level j (1 = finest) occupies [m >> j, m >> (j-1)).
  const double universal = std::sqrt(2.0 * std::log(static_cast<double>(m)));
  auto level = [&](std::size_t j) { return std::span<double>(data.data() + (m >> j), m >> j); };
  const double finest_sigma = median_of_abs(level(1)) / 0.6744897501960817;
  for (std::size_t j = 1; j <= result.levels; ++j) {
    const double sigma =
        params.noise == NoiseEstimate::per_level ? median_of_abs(level(j)) / 0.6744897501960817 : finest_sigma;
    result.level_thresholds.push_back(sigma * universal);
    for (double& c : level(j)) c = soft(c, result.level_thresholds.back());
  }

  if (gsl_wavelet_transform_inverse(wavelet.get(), data.data(), 1, m, workspace.get()) != GSL_SUCCESS)
    throw Error("wavelet: GSL inverse transform failed");
  result.denoised.resize(n);
  for (std::size_t i = 0; i < n; ++i) result.denoised[i] = data[(i + m - shift) % m];
  return result;
}

double max_abs_residual(std::span<const double> x, std::span<const double> denoised) {
  if (x.size() != denoised.size()) throw Error("wavelet: residual of signals with different lengths");
  double largest = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) largest = std::max(largest, std::fabs(x[i] - denoised[i]));
  return largest;
}
}  // namespace eti::features

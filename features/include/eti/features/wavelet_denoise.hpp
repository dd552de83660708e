#pragma once
// Wavelet denoising with GSL's discrete wavelet transform, defined to equal PyWavelets exactly:
//   M      = smallest power of two >= n (at least 2 * filter length)
//   xp     = numpy.pad(x, (0, M - n), mode='symmetric')          (right pad, mirror including the edge sample)
//   L      = pywt.dwt_max_level(M, filter_length)                 (floor(log2(M / (filter_length - 1))))
//   c      = pywt.wavedec(xp, 'db<k/2>', mode='periodization', level=L)
//   for each detail level d = c[j], j = 1..L (per_level noise, the default; MATLAB wden's 'mln'):
//     sigma_j  = median(|d|) / 0.6744897501960817                 (MAD noise estimate of that level)
//     lambda_j = sigma_j * sqrt(2 ln M)                           (universal threshold)
//     d        = pywt.threshold(d, lambda_j, 'soft')
//   (finest_level noise: every level uses sigma_1 of the finest details); the approximation c[0] is kept
//   denoised = pywt.waverec(c, ..., mode='periodization')[:n]
// GSL's gsl_wavelet_daubechies with k coefficients uses the same filters as pywt's 'db<k/2>' but anchors each
// level's filter (k/2 - 1) samples later, so GSL is applied to xp circularly shifted left by k/2 - 1 samples;
// then each level's GSL coefficients are a circular rotation of pywt's (same sign), which soft thresholding and the
// MAD do not see, and the inverse is shifted back.
#include <cstddef>
#include <span>
#include <vector>

namespace eti::features {

enum class NoiseEstimate {
  per_level,     // each level's threshold from that level's MAD: removes every non-sparse band (oscillations)
  finest_level,  // one threshold from the finest level's MAD: removes only white noise
};

struct WaveletDenoising {
  std::size_t daubechies_coefficients = 8;  // GSL's k: 8 = pywt 'db4' (4 vanishing moments)
  NoiseEstimate noise = NoiseEstimate::per_level;
};

struct DenoiseResult {
  std::vector<double> denoised;  // same length as the input
  std::size_t padded_length = 0;
  std::size_t levels = 0;
  std::vector<double> level_thresholds;  // lambda_j for j = 1 (finest) .. levels
};

/// Smallest n for which denoising is defined (one level with the chosen filter needs M >= 2 * k).
std::size_t minimum_denoise_length(const WaveletDenoising& params);

/// Denoises x as described above. Throws eti::Error when x is shorter than minimum_denoise_length or not finite.
DenoiseResult wavelet_denoise(std::span<const double> x, const WaveletDenoising& params);

/// Rocking: max |x - denoised| over the samples of x (same unit as x).
double max_abs_residual(std::span<const double> x, std::span<const double> denoised);
}  // namespace eti::features

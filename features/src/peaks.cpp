#include "eti/features/peaks.hpp"

namespace eti::features {

std::vector<std::size_t> local_maxima(std::span<const double> x) {
  std::vector<std::size_t> midpoints;
  if (x.size() < 3) return midpoints;
  const std::size_t last = x.size() - 1;  // the last sample can't be a maximum
  std::size_t i = 1;
  while (i < last) {
    if (x[i - 1] < x[i]) {
      std::size_t ahead = i + 1;
      while (ahead < last && x[ahead] == x[i]) ++ahead;
      if (x[ahead] < x[i]) {
        midpoints.push_back((i + ahead - 1) / 2);
        i = ahead;  // samples up to `ahead` can't be maxima
      }
    }
    ++i;
  }
  return midpoints;
}

namespace {
Peak prominence_of(std::span<const double> x, std::size_t peak) {
  Peak result;
  result.index = peak;
  const double height = x[peak];
  // Walk left while samples are not higher than the peak, remembering the lowest one (the first lowest wins).
  double left_min = height;
  result.left_base = peak;
  for (std::size_t i = peak + 1; i-- > 0 && x[i] <= height;) {
    if (x[i] < left_min) {
      left_min = x[i];
      result.left_base = i;
    }
  }
  double right_min = height;
  result.right_base = peak;
  for (std::size_t i = peak; i < x.size() && x[i] <= height; ++i) {
    if (x[i] < right_min) {
      right_min = x[i];
      result.right_base = i;
    }
  }
  result.prominence = height - (left_min > right_min ? left_min : right_min);
  return result;
}
}  // namespace

std::vector<Peak> find_prominent_peaks(std::span<const double> x, double min_prominence) {
  std::vector<Peak> peaks;
  for (std::size_t index : local_maxima(x)) {
    Peak peak = prominence_of(x, index);
    if (peak.prominence >= min_prominence) peaks.push_back(peak);
  }
  return peaks;
}
}  // namespace eti::features

#pragma once
// Peak detection with exactly the semantics of SciPy's scipy.signal.find_peaks(x, prominence=p) (SciPy 1.10):
// local maxima found by _local_maxima_1d (flat plateaus count once, at their midpoint rounded down; the first and
// last samples are never peaks; a plateau that runs into the last sample is not a peak), prominences computed by
// _peak_prominences with no window (wlen=None), and a peak kept when its prominence is >= p.
#include <cstddef>
#include <span>
#include <vector>

namespace eti::features {

struct Peak {
  std::size_t index = 0;       // midpoint of the (possibly flat) maximum
  double prominence = 0.0;     // x[index] - max(left_min, right_min)
  std::size_t left_base = 0;   // index of the lowest point left of the peak before a higher sample
  std::size_t right_base = 0;  // same, to the right
};

/// Local maxima of x (SciPy's _local_maxima_1d), in increasing index order. x must be finite.
std::vector<std::size_t> local_maxima(std::span<const double> x);

/// find_peaks(x, prominence=min_prominence): maxima whose prominence is at least min_prominence.
std::vector<Peak> find_prominent_peaks(std::span<const double> x, double min_prominence);
}  // namespace eti::features

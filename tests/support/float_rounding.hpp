#pragma once
// How far two float32 computations of the same prediction may differ by rounding alone.
//
// Two nodes (or one node in two runs) that see the same frames compute the same windows up to
// the order of float32 sums: OpenBLAS picks its kernel by CPU (Haswell kernels on AMD EPYC,
// SkylakeX on Intel AVX-512) and by the alignment and grouping of the subjects batched in one
// product, and the root integrates the steps of the window. The difference is then a few ulps of
// the largest coordinate involved (2.4e-4 cm at root positions of ~450 cm, about 4.5 ulps, was
// seen on an AMD EPYC host), not a fixed number of centimetres. A bound of 64 ulps of that
// magnitude is still 30x below the smallest change a style switch makes (1e-2 cm and more).
#include <algorithm>
#include <cmath>
#include <limits>

namespace stylecast::test {

constexpr double kRoundingUlps = 64.0;

/// The tolerance for values of magnitude up to `magnitude` (in the values' own units).
inline double float_rounding_tolerance(double magnitude) {
  return kRoundingUlps * std::numeric_limits<float>::epsilon() * std::max(1.0, std::abs(magnitude));
}

/// Largest |a_i - b_i| and largest |a_i|, |b_i| of two equally long sequences of values.
struct Difference {
  double max_abs_diff = 0;
  double magnitude = 0;
  double tolerance() const { return float_rounding_tolerance(magnitude); }
};

template <typename GetA, typename GetB>
Difference difference(int n, GetA&& a, GetB&& b) {
  Difference d;
  for (int i = 0; i < n; ++i) {
    const double x = a(i), y = b(i);
    d.max_abs_diff = std::max(d.max_abs_diff, std::abs(x - y));
    d.magnitude = std::max({d.magnitude, std::abs(x), std::abs(y)});
  }
  return d;
}

}  // namespace stylecast::test

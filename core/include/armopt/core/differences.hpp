// The one finite-difference step rule of armopt, used by every difference in the tree (the
// differentiable step's central and forward Jacobians, the transcription's difference Hessians,
// the arm's difference Hessians beyond the exact range).
//
// Step h = c max(1, |z|) with c = eps^(1/3) for central differences and c = eps^(1/2) for
// forward ones: the step that balances truncation, O(h^2) resp. O(h), against round-off,
// O(eps / h), for a function and derivatives of unit scale (Nocedal & Wright, Numerical
// Optimization, 2nd ed., §8.1). The step is made exactly representable, (z + h) - z, so the
// divided difference uses the spacing actually taken.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace armopt::core {

enum class DifferenceKind { Central, Forward };

inline double differenceStep(double z, DifferenceKind kind = DifferenceKind::Central) {
  static const double central = std::cbrt(std::numeric_limits<double>::epsilon());
  static const double forward = std::sqrt(std::numeric_limits<double>::epsilon());
  const double h = (kind == DifferenceKind::Forward ? forward : central) * std::max(1.0, std::abs(z));
  volatile double zh = z + h;  // volatile: keep the rounding of z + h (no algebraic shortcut)
  return zh - z;
}

}  // namespace armopt::core

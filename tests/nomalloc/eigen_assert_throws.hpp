// Force-included before everything in armopt_nomalloc_tests: Eigen's assertions (among them the
// EIGEN_RUNTIME_NO_MALLOC check) throw instead of aborting, and stay on in Release.
#pragma once
#include <stdexcept>
#define eigen_assert(x)                                                           \
  do {                                                                            \
    if (!(x)) throw std::runtime_error("Eigen assertion failed: " #x);            \
  } while (0)

// Helpers shared by the core tests: seeded random arrays and central finite differences.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

namespace gladius::test {

// Fresh random inputs: each test seeds from its own name, so failures reproduce.
template <class T>
std::vector<T> random_vector(std::size_t n, std::uint64_t seed, T lo = T(-1), T hi = T(1)) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> dist(static_cast<double>(lo), static_cast<double>(hi));
  std::vector<T> v(n);
  for (auto& x : v) x = static_cast<T>(dist(rng));
  return v;
}

// d f / d x[i] by central differences with step h (float64).
inline double central_difference(const std::function<double()>& f, double& x, double h) {
  const double saved = x;
  x = saved + h;
  const double plus = f();
  x = saved - h;
  const double minus = f();
  x = saved;
  return (plus - minus) / (2 * h);
}

// |a - b| / max(|a|, |b|, floor): a relative error that tolerates exact zeros.
inline double relative_error(double a, double b, double floor = 1e-6) {
  if (!std::isfinite(a) || !std::isfinite(b)) return INFINITY;
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), floor});
}

}  // namespace gladius::test

#include <ostream>

#include "gladius/mlp.hpp"

namespace gladius {
// Names parameterised shapes in test output.
inline void PrintTo(const MlpSpec& spec, std::ostream* os) {
  *os << spec.describe();
}
}  // namespace gladius

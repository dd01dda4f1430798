// Forward-mode automatic differentiation: a dual number with N directional derivatives,
// nestable (Dual<Dual<double, N>, N> gives exact second derivatives). Used by the
// Euler-Lagrange check formulation (docs/CONVENTIONS.md section 5) and for design gradients.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>

namespace spm::ad {

namespace detail {
/// 8 doubles as one GCC vector (one AVX-512 register where the code is compiled for it, four
/// SSE2 registers in the baseline build), alignment 8 so that it can sit anywhere in memory.
using Lanes8 = double __attribute__((vector_size(64), aligned(8)));

/// Whether Dual<T, N>'s derivative part is computed as one Lanes8.
template <class T, int N>
inline constexpr bool kLanes8 = std::is_same_v<T, double>&& N == 8;

/// Loads 8 derivatives into a vector (a plain unaligned load once inlined).
inline void load(Lanes8& x, const std::array<double, 8>& a) { __builtin_memcpy(&x, a.data(), 64); }
/// Stores a vector into 8 derivatives.
inline void store(std::array<double, 8>& a, const Lanes8& x) { __builtin_memcpy(a.data(), &x, 64); }
}  // namespace detail

template <class T, int N>
struct Dual {
  T v{};
  std::array<T, N> d{};

  Dual() { zero(); }
  Dual(const T& value) : v(value) { zero(); }  // NOLINT: implicit, a constant
  template <class A, std::enable_if_t<std::is_arithmetic_v<A> && !std::is_same_v<A, T>, int> = 0>
  Dual(A value) : Dual(T(value)) {}  // NOLINT: implicit, a constant

  /// Every derivative 0 (for 8 double lanes one vector store, which keeps GCC from splitting d
  /// into its elements and storing later vectors lane by lane).
  void zero() {
    if constexpr (detail::kLanes8<T, N>) {
      detail::store(d, detail::Lanes8{0, 0, 0, 0, 0, 0, 0, 0});
    } else {
      d.fill(T(0));
    }
  }

  /// A variable: value `value`, derivative 1 along direction `k`.
  static Dual variable(const T& value, int k) {
    Dual r(value);
    r.d[static_cast<std::size_t>(k)] = T(1);
    return r;
  }

  Dual& operator+=(const Dual& b) { return *this = *this + b; }
  Dual& operator-=(const Dual& b) { return *this = *this - b; }
  Dual& operator*=(const Dual& b) { return *this = *this * b; }
  Dual& operator/=(const Dual& b) { return *this = *this / b; }

  friend Dual operator+(const Dual& a) { return a; }
  friend Dual operator-(const Dual& a) {
    Dual r;
    r.v = -a.v;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 x;
      detail::load(x, a.d);
      detail::store(r.d, -x);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = -a.d[k];
    }
    return r;
  }
  friend Dual operator+(const Dual& a, const Dual& b) {
    Dual r;
    r.v = a.v + b.v;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 x, y;
      detail::load(x, a.d);
      detail::load(y, b.d);
      detail::store(r.d, x + y);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = a.d[k] + b.d[k];
    }
    return r;
  }
  friend Dual operator-(const Dual& a, const Dual& b) {
    Dual r;
    r.v = a.v - b.v;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 x, y;
      detail::load(x, a.d);
      detail::load(y, b.d);
      detail::store(r.d, x - y);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = a.d[k] - b.d[k];
    }
    return r;
  }
  friend Dual operator*(const Dual& a, const Dual& b) {
    Dual r;
    r.v = a.v * b.v;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 x, y;
      detail::load(x, a.d);
      detail::load(y, b.d);
      detail::store(r.d, x * b.v + a.v * y);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * b.v + a.v * b.d[k];
    }
    return r;
  }
  friend Dual operator/(const Dual& a, const Dual& b) {
    Dual r;
    r.v = a.v / b.v;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 x, y;
      detail::load(x, a.d);
      detail::load(y, b.d);
      detail::store(r.d, (x - r.v * y) / b.v);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = (a.d[k] - r.v * b.d[k]) / b.v;
    }
    return r;
  }
  /// A dual times a constant (a plain number): the derivatives scale, no product rule (the
  /// chain rule with f' = c; a product of two doubles is the same either way round).
  template <class A, std::enable_if_t<std::is_arithmetic_v<A>, int> = 0>
  friend Dual operator*(const Dual& a, A b) {
    return chain(a, a.v * T(b), T(b));
  }
  /// A constant times a dual.
  template <class A, std::enable_if_t<std::is_arithmetic_v<A>, int> = 0>
  friend Dual operator*(A b, const Dual& a) {
    return chain(a, T(b) * a.v, T(b));
  }
  friend bool operator<(const Dual& a, const Dual& b) { return a.v < b.v; }
  friend bool operator>(const Dual& a, const Dual& b) { return a.v > b.v; }
  friend bool operator<=(const Dual& a, const Dual& b) { return a.v <= b.v; }
  friend bool operator>=(const Dual& a, const Dual& b) { return a.v >= b.v; }
  friend bool operator==(const Dual& a, const Dual& b) { return a.v == b.v; }
  friend bool operator!=(const Dual& a, const Dual& b) { return a.v != b.v; }

  /// Chain rule: f(a) with f(a.v) = fv and f'(a.v) = dfv.
  static Dual chain(const Dual& a, const T& fv, const T& dfv) {
    Dual r;
    r.v = fv;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 x;
      detail::load(x, a.d);
      detail::store(r.d, dfv * x);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = dfv * a.d[k];
    }
    return r;
  }

  friend Dual sin(const Dual& a) {
    using std::cos;
    using std::sin;
    return chain(a, sin(a.v), cos(a.v));
  }
  friend Dual cos(const Dual& a) {
    using std::cos;
    using std::sin;
    return chain(a, cos(a.v), -sin(a.v));
  }
  friend Dual tan(const Dual& a) {
    using std::tan;
    const T t = tan(a.v);
    return chain(a, t, T(1) + t * t);
  }
  friend Dual exp(const Dual& a) {
    using std::exp;
    const T e = exp(a.v);
    return chain(a, e, e);
  }
  friend Dual log(const Dual& a) {
    using std::log;
    return chain(a, log(a.v), T(1) / a.v);
  }
  friend Dual sqrt(const Dual& a) {
    using std::sqrt;
    const T s = sqrt(a.v);
    return chain(a, s, T(0.5) / s);
  }
  friend Dual acos(const Dual& a) {
    using std::acos;
    using std::sqrt;
    return chain(a, acos(a.v), -T(1) / sqrt(T(1) - a.v * a.v));
  }
  friend Dual asin(const Dual& a) {
    using std::asin;
    using std::sqrt;
    return chain(a, asin(a.v), T(1) / sqrt(T(1) - a.v * a.v));
  }
  friend Dual atan2(const Dual& y, const Dual& x) {
    using std::atan2;
    Dual r;
    r.v = atan2(y.v, x.v);
    const T den = x.v * x.v + y.v * y.v;
    if constexpr (detail::kLanes8<T, N>) {
      detail::Lanes8 xd, yd;
      detail::load(xd, x.d);
      detail::load(yd, y.d);
      detail::store(r.d, (x.v * yd - y.v * xd) / den);
    } else {
      for (int k = 0; k < N; ++k) r.d[k] = (x.v * y.d[k] - y.v * x.d[k]) / den;
    }
    return r;
  }
  friend Dual abs(const Dual& a) { return a.v < T(0) ? -a : a; }
  friend Dual fabs(const Dual& a) { return abs(a); }
  friend bool isfinite(const Dual& a) {
    using std::isfinite;
    if (!isfinite(a.v)) return false;
    for (int k = 0; k < N; ++k)
      if (!isfinite(a.d[k])) return false;
    return true;
  }
};

/// The plain value of a scalar (a double, or a dual number at any depth).
inline double value(double a) { return a; }
template <class T, int N>
double value(const Dual<T, N>& a) {
  return value(a.v);
}

}  // namespace spm::ad

namespace Eigen {
template <class T, int N>
struct NumTraits<spm::ad::Dual<T, N>> : GenericNumTraits<spm::ad::Dual<T, N>> {
  using Real = spm::ad::Dual<T, N>;
  using NonInteger = Real;
  using Nested = Real;
  using Literal = Real;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 1,
    AddCost = 2 * (N + 1),
    MulCost = 3 * (N + 1)
  };
  static Real epsilon() { return Real(NumTraits<T>::epsilon()); }
  static Real dummy_precision() { return Real(NumTraits<T>::dummy_precision()); }
  static Real highest() { return Real(NumTraits<T>::highest()); }
  static Real lowest() { return Real(NumTraits<T>::lowest()); }
  static int digits10() { return NumTraits<T>::digits10(); }
};
}  // namespace Eigen

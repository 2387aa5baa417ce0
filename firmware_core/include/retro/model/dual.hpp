#pragma once
// A fixed-size forward-mode dual number: value a and N directional derivatives v (a + v eps, eps^2 = 0).
//
// Used by derivatives.hpp to differentiate RNEA with respect to q and qd in one pass (N = 14), and by the
// tests to differentiate any templated algorithm. Arithmetic with the underlying scalar S mixes freely
// (double * Dual), so model parameters stay plain numbers and cost nothing extra. Fixed-size, no heap.
#include <cmath>

#include <Eigen/Core>

namespace retro::model {

template <typename S, int N>
struct Dual {
  using Tangent = Eigen::Array<S, N, 1>;
  S a = S(0);
  Tangent v = Tangent::Zero();

  Dual() noexcept = default;
  // Implicit from a constant (derivatives zero), so that S(…) literals work in generic code.
  Dual(S value) noexcept : a(value), v(Tangent::Zero()) {}  // NOLINT(google-explicit-constructor)
  Dual(S value, const Tangent& tangent) noexcept : a(value), v(tangent) {}
  // The k-th unit direction: value x, derivative 1 along direction k.
  static Dual variable(S x, int k) noexcept {
    Dual d(x);
    d.v(k) = S(1);
    return d;
  }

  Dual& operator+=(const Dual& o) noexcept { a += o.a; v += o.v; return *this; }
  Dual& operator-=(const Dual& o) noexcept { a -= o.a; v -= o.v; return *this; }
  Dual& operator*=(const Dual& o) noexcept { v = v * o.a + o.v * a; a *= o.a; return *this; }
  Dual& operator/=(const Dual& o) noexcept { *this = *this / o; return *this; }
  Dual& operator+=(S o) noexcept { a += o; return *this; }
  Dual& operator-=(S o) noexcept { a -= o; return *this; }
  Dual& operator*=(S o) noexcept { a *= o; v *= o; return *this; }
  Dual& operator/=(S o) noexcept { a /= o; v /= o; return *this; }

  friend Dual operator+(const Dual& x) noexcept { return x; }
  friend Dual operator-(const Dual& x) noexcept { return Dual(-x.a, -x.v); }
  friend Dual operator+(const Dual& x, const Dual& y) noexcept { return Dual(x.a + y.a, x.v + y.v); }
  friend Dual operator-(const Dual& x, const Dual& y) noexcept { return Dual(x.a - y.a, x.v - y.v); }
  friend Dual operator*(const Dual& x, const Dual& y) noexcept { return Dual(x.a * y.a, x.v * y.a + y.v * x.a); }
  friend Dual operator/(const Dual& x, const Dual& y) noexcept {
    const S inv = S(1) / y.a;
    const S q = x.a * inv;
    return Dual(q, (x.v - y.v * q) * inv);
  }
  friend Dual operator+(const Dual& x, S y) noexcept { return Dual(x.a + y, x.v); }
  friend Dual operator+(S x, const Dual& y) noexcept { return Dual(x + y.a, y.v); }
  friend Dual operator-(const Dual& x, S y) noexcept { return Dual(x.a - y, x.v); }
  friend Dual operator-(S x, const Dual& y) noexcept { return Dual(x - y.a, -y.v); }
  friend Dual operator*(const Dual& x, S y) noexcept { return Dual(x.a * y, x.v * y); }
  friend Dual operator*(S x, const Dual& y) noexcept { return Dual(x * y.a, y.v * x); }
  friend Dual operator/(const Dual& x, S y) noexcept { return Dual(x.a / y, x.v / y); }
  friend Dual operator/(S x, const Dual& y) noexcept {
    const S q = x / y.a;
    return Dual(q, y.v * (-q / y.a));
  }

  // Comparisons look at the value only.
  friend bool operator<(const Dual& x, const Dual& y) noexcept { return x.a < y.a; }
  friend bool operator>(const Dual& x, const Dual& y) noexcept { return x.a > y.a; }
  friend bool operator<=(const Dual& x, const Dual& y) noexcept { return x.a <= y.a; }
  friend bool operator>=(const Dual& x, const Dual& y) noexcept { return x.a >= y.a; }
  friend bool operator==(const Dual& x, const Dual& y) noexcept { return x.a == y.a; }
  friend bool operator!=(const Dual& x, const Dual& y) noexcept { return x.a != y.a; }

  friend Dual sin(const Dual& x) noexcept { using std::cos; using std::sin; return Dual(sin(x.a), x.v * cos(x.a)); }
  friend Dual cos(const Dual& x) noexcept { using std::cos; using std::sin; return Dual(cos(x.a), x.v * (-sin(x.a))); }
  friend Dual exp(const Dual& x) noexcept { using std::exp; const S e = exp(x.a); return Dual(e, x.v * e); }
  // sqrt at 0 has an infinite derivative; callers avoid it (the model never takes sqrt of zero).
  friend Dual sqrt(const Dual& x) noexcept { using std::sqrt; const S r = sqrt(x.a); return Dual(r, x.v * (S(0.5) / r)); }
  friend Dual abs(const Dual& x) noexcept { return x.a < S(0) ? -x : x; }
  friend bool isfinite(const Dual& x) noexcept {
    using std::isfinite;
    if (!isfinite(x.a)) return false;
    for (int k = 0; k < N; ++k)
      if (!isfinite(x.v(k))) return false;
    return true;
  }
};

}  // namespace retro::model

namespace Eigen {
template <typename S, int N>
struct NumTraits<retro::model::Dual<S, N>> : NumTraits<S> {
  using Real = retro::model::Dual<S, N>;
  using NonInteger = retro::model::Dual<S, N>;
  using Nested = retro::model::Dual<S, N>;
  using Literal = retro::model::Dual<S, N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 1 + N,
    AddCost = 1 + N,
    MulCost = 1 + 2 * N,
  };
};
template <typename S, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<retro::model::Dual<S, N>, S, BinaryOp> {
  using ReturnType = retro::model::Dual<S, N>;
};
template <typename S, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<S, retro::model::Dual<S, N>, BinaryOp> {
  using ReturnType = retro::model::Dual<S, N>;
};
}  // namespace Eigen

#pragma once
// Small fixed-size dense kernels of the DDP backward pass (column-major Eigen storage throughout).
//
// gemm / gemm_acc:  C = C0 + X * Y (or X * Y), C += X * Y  for fixed M x KD times KD x N, register-blocked on Eigen's packets
//   (AVX2: 4 doubles). A column of M rows is covered by ceil(M / PS) packets; the last one starts at
//   M - PS and overlaps the one before (rows 10..13 and 8..11 for M = 14, PS = 4). Overlapping lanes
//   compute the same sums in the same order, so storing both is consistent; every load and store stays
//   inside the matrix. All accumulators of a column block are loaded before and stored after the k
//   loop, so the overlap never reads a value already updated. A block of NB columns keeps MP * NB
//   accumulators and the MP packets of one column of X in registers (NB from the register count).
//   Without packets (PS == 1: no SIMD, e.g. the Cortex-M7 build, or a non-vectorisable scalar) or for
//   M < PS it is Eigen's product with .noalias().
// cholesky_in_place:  the lower Cholesky factor of a symmetric N x N matrix (only its lower triangle is
//   read), with failure (false) when a pivot is not positive or not finite: NaN anywhere in the lower
//   triangle reaches a later pivot, so the check also rejects non-finite input.
// llt_solve / llt_solve_right:  x = -H^-1 g and X = -Z H^-1 (Z is NX x N, H = L L');
// lower_triangular_inverse: L^-1 (the backward pass forms K' = -(Z L^-T) L^-1 with two gemm calls).
// Deterministic: fixed loop bounds and a fixed order of every sum.
#include <cmath>
#include <type_traits>

#include <Eigen/Core>

#include "retro/core/fixed_types.hpp"

namespace retro::ddp::kernels {

namespace detail {
template <typename S>
using Packet = typename Eigen::internal::packet_traits<S>::type;
template <typename S>
inline constexpr int packet_size = Eigen::internal::unpacket_traits<Packet<S>>::size;
#ifdef EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS
inline constexpr int kRegisters = EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS;
#else
inline constexpr int kRegisters = 16;
#endif
// Row offset of packet p of a column of M rows (the last one overlaps: starts at M - PS).
template <int M, int PS>
constexpr int packet_row(int p) noexcept {
  return (p + 1) * PS <= M ? p * PS : M - PS;
}

// Columns [j0, j0 + NB) of C = C0 + X * Y (C0 null: C = X * Y; C0 may be C).
template <typename S, int M, int KD, int N, int NB>
inline void gemm_block(const S* X, const S* Y, const S* C0, S* C, int j0) noexcept {
  using P = Packet<S>;
  constexpr int PS = packet_size<S>;
  constexpr int MP = (M + PS - 1) / PS;
  P acc[NB][MP];
#pragma GCC unroll 16
  for (int jj = 0; jj < NB; ++jj)
#pragma GCC unroll 16
    for (int p = 0; p < MP; ++p)
      acc[jj][p] = C0 != nullptr ? Eigen::internal::ploadu<P>(C0 + (j0 + jj) * M + packet_row<M, PS>(p))
                                 : Eigen::internal::pset1<P>(S(0));
  for (int k = 0; k < KD; ++k) {
    P x[MP];
#pragma GCC unroll 16
    for (int p = 0; p < MP; ++p) x[p] = Eigen::internal::ploadu<P>(X + k * M + packet_row<M, PS>(p));
#pragma GCC unroll 16
    for (int jj = 0; jj < NB; ++jj) {
      const P y = Eigen::internal::pset1<P>(Y[(j0 + jj) * KD + k]);
#pragma GCC unroll 16
      for (int p = 0; p < MP; ++p) acc[jj][p] = Eigen::internal::pmadd(x[p], y, acc[jj][p]);
    }
  }
#pragma GCC unroll 16
  for (int jj = 0; jj < NB; ++jj)
#pragma GCC unroll 16
    for (int p = 0; p < MP; ++p) Eigen::internal::pstoreu(C + (j0 + jj) * M + packet_row<M, PS>(p), acc[jj][p]);
}
}  // namespace detail

// C = C0 + X * Y, or C = X * Y when C0 is null. C must not alias X or Y; C0 may be C.
template <typename S, int M, int KD, int N>
inline void gemm(const Mat<S, M, KD>& X, const Mat<S, KD, N>& Y, const std::type_identity_t<Mat<S, M, N>>* C0,
                 Mat<S, M, N>& C) noexcept {
  static_assert(is_fixed_dimension<M> && is_fixed_dimension<KD> && is_fixed_dimension<N>, "gemm: fixed sizes");
  constexpr int PS = detail::packet_size<S>;
  if constexpr (PS == 1 || M < PS) {
    if (C0 == nullptr) {
      C.noalias() = X * Y;
    } else {
      if (C0 != &C) C = *C0;
      C.noalias() += X * Y;
    }
  } else {
    constexpr int MP = (M + PS - 1) / PS;
    constexpr int NB0 = (detail::kRegisters - 2 - MP) / MP;
    constexpr int NB = NB0 < 1 ? 1 : (NB0 > N ? N : NB0);
    constexpr int full = N / NB;
    constexpr int tail = N - full * NB;
    const S* c0 = C0 == nullptr ? nullptr : C0->data();
    for (int b = 0; b < full; ++b) detail::gemm_block<S, M, KD, N, NB>(X.data(), Y.data(), c0, C.data(), b * NB);
    if constexpr (tail > 0) detail::gemm_block<S, M, KD, N, tail>(X.data(), Y.data(), c0, C.data(), full * NB);
  }
}
// C += X * Y.
template <typename S, int M, int KD, int N>
inline void gemm_acc(const Mat<S, M, KD>& X, const Mat<S, KD, N>& Y, Mat<S, M, N>& C) noexcept {
  gemm<S, M, KD, N>(X, Y, &C, C);
}

// In-place lower Cholesky factor of A (lower triangle read and overwritten; the strict upper triangle
// is left as it was). False when a pivot is not positive and finite (A not positive definite, or a
// non-finite entry in the lower triangle); A is then partially overwritten.
template <typename S, int N>
[[nodiscard]] inline bool cholesky_in_place(Mat<S, N, N>& A) noexcept {
  static_assert(is_fixed_dimension<N>, "cholesky_in_place: fixed size");
  for (int j = 0; j < N; ++j) {
    S d = A(j, j);
    for (int k = 0; k < j; ++k) d -= A(j, k) * A(j, k);
    if (!(d > S(0)) || !std::isfinite(d)) return false;
    const S ljj = std::sqrt(d);
    A(j, j) = ljj;
    const S inv = S(1) / ljj;
    for (int i = j + 1; i < N; ++i) {
      S s = A(i, j);
      for (int k = 0; k < j; ++k) s -= A(i, k) * A(j, k);
      A(i, j) = s * inv;
    }
  }
  return true;
}

// Linv = L^-1 for a lower-triangular L with a positive diagonal (its strict upper triangle is ignored;
// Linv's is set to zero). Rows and columns of L equal to the identity stay the identity, so a masked
// factor (box_qp.hpp) gives a masked inverse whose products leave the clamped entries at zero.
template <typename S, int N>
inline void lower_triangular_inverse(const Mat<S, N, N>& L, Mat<S, N, N>& Linv) noexcept {
  Linv.setZero();
  for (int j = 0; j < N; ++j) {
    Linv(j, j) = S(1) / L(j, j);
    for (int i = j + 1; i < N; ++i) {
      S s = S(0);
      for (int k = j; k < i; ++k) s += L(i, k) * Linv(k, j);
      Linv(i, j) = -s / L(i, i);
    }
  }
}

// x = -Linv' (Linv g) = -(L L')^-1 g, with Linv = L^-1 lower.
template <typename S, int N>
inline void inverse_solve_negated(const Mat<S, N, N>& Linv, const Vec<S, N>& g, Vec<S, N>& x) noexcept {
  Vec<S, N> y;
  for (int i = 0; i < N; ++i) {
    S s = S(0);
    for (int k = 0; k <= i; ++k) s += Linv(i, k) * g(k);
    y(i) = s;
  }
  for (int i = 0; i < N; ++i) {
    S s = S(0);
    for (int k = i; k < N; ++k) s += Linv(k, i) * y(k);
    x(i) = -s;
  }
}

// x = -(L L')^-1 g (L lower, as left by cholesky_in_place or Eigen::LLT::matrixLLT()).
template <typename S, int N>
inline void llt_solve_negated(const Mat<S, N, N>& L, const Vec<S, N>& g, Vec<S, N>& x) noexcept {
  for (int i = 0; i < N; ++i) {
    S s = -g(i);
    for (int k = 0; k < i; ++k) s -= L(i, k) * x(k);
    x(i) = s / L(i, i);
  }
  for (int i = N - 1; i >= 0; --i) {
    S s = x(i);
    for (int k = i + 1; k < N; ++k) s -= L(k, i) * x(k);
    x(i) = s / L(i, i);
  }
}

// X = -Z (L L')^-1 for Z with NR rows (X and Z may be the same matrix). Column operations on columns
// of NR contiguous entries: Z L^-T by forward substitution over the columns, then (.) L^-1 backward.
template <typename S, int NR, int N>
inline void llt_solve_right_negated(const Mat<S, N, N>& L, const Mat<S, NR, N>& Z, Mat<S, NR, N>& X) noexcept {
  for (int j = 0; j < N; ++j) {
    Vec<S, NR> c = -Z.col(j);
    for (int k = 0; k < j; ++k) c -= L(j, k) * X.col(k);
    X.col(j) = c / L(j, j);
  }
  for (int j = N - 1; j >= 0; --j) {
    Vec<S, NR> c = X.col(j);
    for (int k = j + 1; k < N; ++k) c -= L(k, j) * X.col(k);
    X.col(j) = c / L(j, j);
  }
}

}  // namespace retro::ddp::kernels

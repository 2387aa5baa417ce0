#pragma once
// Small fixed-size dense kernels of the DDP backward pass (column-major Eigen storage throughout).
//
// gemm / gemm_acc:  C = C0 + X * Y (or X * Y), C += X * Y  for fixed M x KD times KD x N, register-blocked on Eigen's packets
//   (AVX2: 4 doubles). A column of M rows is covered by ceil(M / PS) packets; the last one starts at
//   M - PS and overlaps the one before (rows 10..13 and 8..11 for M = 14, PS = 4). Overlapping lanes
//   compute the same sums in the same order, so storing both is consistent; every load and store stays
//   inside the matrix. All accumulators of a block are loaded before and stored after the k loop, and
//   the overlapping packet is in the same row group as the one it overlaps, so the overlap never reads
//   a value already updated. A block (2 packets of rows, NB columns) keeps 2 NB accumulators and the
//   2 packets of X in registers (NB from the register count: 6 on AVX2).
//   Without packets (PS == 1: no SIMD, e.g. the Cortex-M7 build, or a non-vectorisable scalar) or for
//   M < PS it is Eigen's product with .noalias().
// cholesky_in_place:  the lower Cholesky factor of a symmetric N x N matrix (only its lower triangle is
//   read), with failure (false) when a pivot is not positive or not finite: NaN anywhere in the lower
//   triangle reaches a later pivot, so the check also rejects non-finite input.
// lower_triangular_inverse, negated_inverse_from_factor: L^-1 and -(L L')^-1 (the backward pass forms
// K' = Z (-H^-1) and k = (-H^-1) Q_u with one product each).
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

// Columns [j0, j0 + NB), packets [p0, p0 + G) of C = C0 + X * Y (C0 null: C = X * Y; C0 may be C).
template <typename S, int M, int KD, int N, int NB, int G>
inline void gemm_block(const S* X, const S* Y, const S* C0, S* C, int p0, int j0) noexcept {
  using P = Packet<S>;
  constexpr int PS = packet_size<S>;
  P acc[NB][G];
#pragma GCC unroll 16
  for (int jj = 0; jj < NB; ++jj)
#pragma GCC unroll 16
    for (int p = 0; p < G; ++p)
      acc[jj][p] = C0 != nullptr ? Eigen::internal::ploadu<P>(C0 + (j0 + jj) * M + packet_row<M, PS>(p0 + p))
                                 : Eigen::internal::pset1<P>(S(0));
  for (int k = 0; k < KD; ++k) {
    P x[G];
#pragma GCC unroll 16
    for (int p = 0; p < G; ++p) x[p] = Eigen::internal::ploadu<P>(X + k * M + packet_row<M, PS>(p0 + p));
#pragma GCC unroll 16
    for (int jj = 0; jj < NB; ++jj) {
      const P y = Eigen::internal::pset1<P>(Y[(j0 + jj) * KD + k]);
#pragma GCC unroll 16
      for (int p = 0; p < G; ++p) acc[jj][p] = Eigen::internal::pmadd(x[p], y, acc[jj][p]);
    }
  }
#pragma GCC unroll 16
  for (int jj = 0; jj < NB; ++jj)
#pragma GCC unroll 16
    for (int p = 0; p < G; ++p) Eigen::internal::pstoreu(C + (j0 + jj) * M + packet_row<M, PS>(p0 + p), acc[jj][p]);
}

// Every column of packets [p0, p0 + G), in blocks of at most as many columns as the registers hold
// (G * NB accumulators, G packets of X, one broadcast), the blocks balanced.
template <typename S, int M, int KD, int N, int G>
inline void gemm_rows(const S* X, const S* Y, const S* C0, S* C, int p0) noexcept {
  constexpr int NB0 = (kRegisters - 2 - G) / G;
  constexpr int NB_max = NB0 < 1 ? 1 : (NB0 > N ? N : NB0);
  constexpr int blocks = (N + NB_max - 1) / NB_max;
  constexpr int NB = (N + blocks - 1) / blocks;  // balanced: 14 columns as 5 + 5 + 4, not 6 + 6 + 2
  constexpr int full = N / NB;
  constexpr int tail = N - full * NB;
  for (int b = 0; b < full; ++b) gemm_block<S, M, KD, N, NB, G>(X, Y, C0, C, p0, b * NB);
  if constexpr (tail > 0) gemm_block<S, M, KD, N, tail, G>(X, Y, C0, C, p0, full * NB);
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
    // Rows in groups of two packets (measured faster than all packets of a column at once: the X
    // packets stay in registers and each broadcast feeds 2 FMAs, with up to 6 columns per block on
    // AVX2); the last group takes the remaining 2 or 3 packets, so the overlapping last packet is in
    // the same group as the one it overlaps and C0 == C stays safe.
    constexpr int MP = (M + PS - 1) / PS;
    constexpr int G = MP >= 2 ? 2 : 1;
    constexpr int NG = MP / G;
    constexpr int GL = MP - (NG - 1) * G;
    const S* c0 = C0 == nullptr ? nullptr : C0->data();
    for (int gi = 0; gi + 1 < NG; ++gi) detail::gemm_rows<S, M, KD, N, G>(X.data(), Y.data(), c0, C.data(), gi * G);
    detail::gemm_rows<S, M, KD, N, GL>(X.data(), Y.data(), c0, C.data(), (NG - 1) * G);
  }
}
// C += X * Y.
template <typename S, int M, int KD, int N>
inline void gemm_acc(const Mat<S, M, KD>& X, const Mat<S, KD, N>& Y, Mat<S, M, N>& C) noexcept {
  gemm<S, M, KD, N>(X, Y, &C, C);
}

// V = (W + W') / 2, written once per pair (bit-identical to Eigen's S(0.5) * (W + W.transpose())).
template <typename S, int N>
inline void symmetrise(const Mat<S, N, N>& W, Mat<S, N, N>& V) noexcept {
  for (int j = 0; j < N; ++j) {
    V(j, j) = S(0.5) * (W(j, j) + W(j, j));
    for (int i = j + 1; i < N; ++i) {
      const S v = S(0.5) * (W(i, j) + W(j, i));
      V(i, j) = v;
      V(j, i) = v;
    }
  }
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
  for (int j = 0; j < N; ++j) Linv(j, j) = S(1) / L(j, j);
  for (int j = 0; j < N; ++j) {
    for (int i = j + 1; i < N; ++i) {
      S s = S(0);
      for (int k = j; k < i; ++k) s += L(i, k) * Linv(k, j);
      Linv(i, j) = -s * Linv(i, i);
    }
  }
}

// NegHinv = -(L L')^-1 = -L^-T L^-1 from the lower factor L (Linv, NegLinvT: scratch). Bit-symmetric:
// entries (i, j) and (j, i) are the same products summed in the same order. With a masked factor the
// clamped rows and columns are those of -I.
template <typename S, int N>
inline void negated_inverse_from_factor(const Mat<S, N, N>& L, Mat<S, N, N>& Linv, Mat<S, N, N>& NegLinvT,
                                        Mat<S, N, N>& NegHinv) noexcept {
  lower_triangular_inverse<S, N>(L, Linv);
  NegLinvT = -Linv.transpose();
  gemm<S, N, N, N>(NegLinvT, Linv, nullptr, NegHinv);
}

}  // namespace retro::ddp::kernels

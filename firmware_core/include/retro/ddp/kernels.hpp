#pragma once
// Small fixed-size dense kernels of the DDP backward pass (column-major Eigen storage throughout).
//
// Every kernel works on columns of M rows with the column packet of M (the widest of Eigen's packet and
// its half that M fills: 4 doubles on AVX2; 8 on AVX-512, or 4 for M < 8). A column of M rows is
// covered by ceil(M / PS) packets; the last one starts at M - PS and overlaps the one before (rows
// 10..13 and 8..11 for M = 14, PS = 4). Each lane of a packet is its own chain of operations, so the
// overlapping lanes compute the same values in the same order and storing both is consistent; every
// load and store stays inside the matrix. Each output element is the same sequence of fused
// multiply-adds whatever the packet width, so the AVX2 and the AVX-512 build give the same bits (checked
// on reference problem 3: V_xx, V_x, K, k equal bit for bit). Without a column packet (PS == 1: no SIMD,
// e.g. the Cortex-M7 build, or M below the half packet) each kernel is the same formula in scalar code
// (or Eigen's fixed-size product), allocation-free.
//
// gemm / gemm_acc:  C = C0 + X * Y (or X * Y), C += X * Y  for fixed M x KD times KD x N, register-blocked:
//   all accumulators of a block are loaded before and stored after the k loop, and the overlapping
//   packet is in the same row group as the one it overlaps, so C0 == C never reads a value already
//   updated. A block (2 packets of rows, NB columns) keeps 2 NB accumulators and the 2 packets of X in
//   registers (NB from the register count: 5 on AVX2's 16, 14 on AVX-512's 32). The blocks are forced
//   inline (measured: the calls cost about 3% of the backward pass).
// gemm_lower:  C = C0 + X * Y + X2 * Y2 for a square C of which only the lower triangle is needed
//   (V_xx = l_xx + f_x' V' f_x + M' K): a packet of rows computes only the columns up to its last row,
//   about a fifth fewer multiply-adds at 14, and the two products share one pass over C. The entries
//   above the diagonal are unspecified.
// gemv / gemv_acc:  y = y0 + X v and y += X v (column axpys on the packets).
// transpose:  A' in 4 x 4 packet blocks (AVX: Eigen's in-register ptranspose), else Eigen's transpose.
// mirror_lower:  V = W's lower triangle mirrored (a bit-symmetric matrix).
// ldlt_in_place:  H = L D L' of a symmetric N x N matrix (only its lower triangle is read), with failure
//   (false) when a pivot is not positive or not finite: NaN anywhere in the lower triangle reaches a
//   later pivot, so the check also rejects non-finite input. ldlt_from_cholesky: the same form of a
//   Cholesky factor.
// negated_spd_solve_right:  X = -B H^-1 (the gains K' = -Q_xu H^-1) and x = -H^-1 b (the step k) by two
//   triangular sweeps over the columns of B, vectorised over its rows. A masked factor (identity rows
//   and columns, box_qp.hpp) with the clamped columns of B zeroed gives exactly zero clamped columns.
// Deterministic: fixed loop bounds and a fixed order of every sum.
#include <cmath>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "retro/core/fixed_types.hpp"

// Packet types (__m256d, ...) as template arguments lose their alignment attribute, which GCC warns
// about; every load and store here is the explicitly unaligned ploadu/pstoreu, so nothing relies on it.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"

namespace retro::ddp::kernels {

namespace detail {
template <typename S>
using FullPacket = typename Eigen::internal::packet_traits<S>::type;
template <typename P>
inline constexpr int size_of = Eigen::internal::unpacket_traits<P>::size;
template <typename P>
using HalfOf = typename Eigen::internal::unpacket_traits<P>::half;

// The column packet of M rows: the full packet if M fills it, else the half packet if M fills that,
// else none (void: the scalar or Eigen path).
template <typename S, int M>
struct ColumnPacket {
  using Full = FullPacket<S>;
  using Half = HalfOf<Full>;
  static constexpr bool full = size_of<Full> > 1 && M >= size_of<Full>;
  static constexpr bool half = !full && size_of<Half> > 1 && size_of<Half> < size_of<Full> && M >= size_of<Half>;
  using type = std::conditional_t<full, Full, std::conditional_t<half, Half, void>>;
};
template <typename S, int M>
using ColumnPacketOf = typename ColumnPacket<S, M>::type;
template <typename S, int M>
inline constexpr bool has_column_packet = !std::is_void_v<ColumnPacketOf<S, M>>;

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

// Calls f.template operator()<I>() for I = 0 .. N-1 (a compile-time loop without recursion).
template <int N, typename F>
inline void static_for(F&& f) noexcept {
  [&]<int... I>(std::integer_sequence<int, I...>) { (f.template operator()<I>(), ...); }(std::make_integer_sequence<int, N>{});
}

// The operands of C = C0 + X * Y + X2 * Y2 (X: M x KD, Y: KD x N, X2: M x KD2, Y2: KD2 x N; KD2 = 0: no
// second term). C0 null: no C0 term; C0 may be C.
template <typename S>
struct GemmOperands {
  const S* X;
  const S* Y;
  const S* X2;
  const S* Y2;
  const S* C0;
  S* C;
};

// Columns [j0, j0 + NB), packets [p0, p0 + G) of C. Each element is one chain of fused multiply-adds:
// C0, then the KD terms of X * Y in order, then the KD2 terms of X2 * Y2.
template <typename P, typename S, int M, int KD, int KD2, int NB, int G>
__attribute__((always_inline)) inline void gemm_block(const GemmOperands<S>& o, int p0, int j0) noexcept {
  constexpr int PS = size_of<P>;
  P acc[NB][G];
#pragma GCC unroll 16
  for (int jj = 0; jj < NB; ++jj)
#pragma GCC unroll 16
    for (int p = 0; p < G; ++p)
      acc[jj][p] = o.C0 != nullptr ? Eigen::internal::ploadu<P>(o.C0 + (j0 + jj) * M + packet_row<M, PS>(p0 + p))
                                   : Eigen::internal::pset1<P>(S(0));
  const auto terms = [&](const S* X, const S* Y, auto kd) {
    constexpr int K = decltype(kd)::value;
#pragma GCC unroll 2  // measured: as fast as 4 or 16 on AVX2 and AVX-512, and the code stays small
    for (int k = 0; k < K; ++k) {
      P x[G];
#pragma GCC unroll 16
      for (int p = 0; p < G; ++p) x[p] = Eigen::internal::ploadu<P>(X + k * M + packet_row<M, PS>(p0 + p));
#pragma GCC unroll 16
      for (int jj = 0; jj < NB; ++jj) {
        const P y = Eigen::internal::pset1<P>(Y[(j0 + jj) * K + k]);
#pragma GCC unroll 16
        for (int p = 0; p < G; ++p) acc[jj][p] = Eigen::internal::pmadd(x[p], y, acc[jj][p]);
      }
    }
  };
  terms(o.X, o.Y, std::integral_constant<int, KD>{});
  if constexpr (KD2 > 0) terms(o.X2, o.Y2, std::integral_constant<int, KD2>{});
#pragma GCC unroll 16
  for (int jj = 0; jj < NB; ++jj)
#pragma GCC unroll 16
    for (int p = 0; p < G; ++p) Eigen::internal::pstoreu(o.C + (j0 + jj) * M + packet_row<M, PS>(p0 + p), acc[jj][p]);
}

// Columns [0, NC) of packets [p0, p0 + G), in blocks of at most as many columns as the registers hold
// (G * NB accumulators, G packets of X, one broadcast), the blocks balanced.
template <typename P, typename S, int M, int KD, int KD2, int NC, int G>
inline void gemm_rows(const GemmOperands<S>& o, int p0) noexcept {
  constexpr int NB0 = (kRegisters - 2 - G) / G;
  constexpr int NB_max = NB0 < 1 ? 1 : (NB0 > NC ? NC : NB0);
  constexpr int blocks = (NC + NB_max - 1) / NB_max;
  constexpr int NB = (NC + blocks - 1) / blocks;  // balanced: 14 columns as 5 + 5 + 4, not 6 + 6 + 2
  constexpr int full = NC / NB;
  constexpr int tail = NC - full * NB;
  for (int b = 0; b < full; ++b) gemm_block<P, S, M, KD, KD2, NB, G>(o, p0, b * NB);
  if constexpr (tail > 0) gemm_block<P, S, M, KD, KD2, tail, G>(o, p0, full * NB);
}

// C on the packets; Lower: a square C of which each row group is computed only up to the column of its
// last row. Rows in groups of two packets (measured faster than all packets of a column at once: the X
// packets stay in registers and each broadcast feeds 2 FMAs); the last group takes the remaining 2 or 3
// packets, so the overlapping last packet is in the same group as the one it overlaps. Lower: groups of
// one packet (measured faster: more of the upper triangle skipped).
template <bool Lower, typename S, int M, int KD, int KD2, int N>
inline void gemm_packets(const GemmOperands<S>& o) noexcept {
  using P = ColumnPacketOf<S, M>;
  constexpr int PS = size_of<P>;
  constexpr int MP = (M + PS - 1) / PS;
  constexpr int G = (MP >= 2 && !Lower) ? 2 : 1;
  constexpr int NG = MP / G;
  constexpr int GL = MP - (NG - 1) * G;
  static_for<NG>([&]<int g>() {
    constexpr int Gg = g + 1 < NG ? G : GL;
    constexpr int row_end = packet_row<M, PS>(g * G + Gg - 1) + PS;
    constexpr int NC = Lower ? (row_end < N ? row_end : N) : N;
    gemm_rows<P, S, M, KD, KD2, NC, Gg>(o, g * G);
  });
}
}  // namespace detail

// C = C0 + X * Y, or C = X * Y when C0 is null. C must not alias X or Y; C0 may be C.
template <typename S, int M, int KD, int N>
inline void gemm(const Mat<S, M, KD>& X, const Mat<S, KD, N>& Y, const std::type_identity_t<Mat<S, M, N>>* C0,
                 Mat<S, M, N>& C) noexcept {
  static_assert(is_fixed_dimension<M> && is_fixed_dimension<KD> && is_fixed_dimension<N>, "gemm: fixed sizes");
  if constexpr (!detail::has_column_packet<S, M>) {
    if (C0 == nullptr) {
      C.noalias() = X * Y;
    } else {
      if (C0 != &C) C = *C0;
      C.noalias() += X * Y;
    }
  } else {
    detail::gemm_packets<false, S, M, KD, 0, N>({X.data(), Y.data(), nullptr, nullptr, C0 == nullptr ? nullptr : C0->data(), C.data()});
  }
}
// C += X * Y.
template <typename S, int M, int KD, int N>
inline void gemm_acc(const Mat<S, M, KD>& X, const Mat<S, KD, N>& Y, Mat<S, M, N>& C) noexcept {
  gemm<S, M, KD, N>(X, Y, &C, C);
}

// The lower triangle (i >= j) of C = C0 + X * Y + X2 * Y2 for a square C (C0 must not be C; neither
// aliases an operand). Entries above the diagonal are unspecified. Each lower entry is one chain:
// C0, the terms of X * Y, then those of X2 * Y2 (the same bits as gemm into a temporary, then gemm
// from it, without storing and reloading the temporary).
template <typename S, int M, int KD, int KD2>
inline void gemm_lower(const Mat<S, M, KD>& X, const Mat<S, KD, M>& Y, const Mat<S, M, KD2>& X2,
                       const Mat<S, KD2, M>& Y2, const std::type_identity_t<Mat<S, M, M>>& C0, Mat<S, M, M>& C) noexcept {
  static_assert(is_fixed_dimension<M> && is_fixed_dimension<KD> && is_fixed_dimension<KD2>, "gemm_lower: fixed sizes");
  if constexpr (!detail::has_column_packet<S, M>) {
    // The same chains in scalar code (Eigen's triangular product may use a heap-allocated blocking).
    for (int j = 0; j < M; ++j)
      for (int i = j; i < M; ++i) {
        S c = C0(i, j);
        for (int k = 0; k < KD; ++k) c += X(i, k) * Y(k, j);
        for (int k = 0; k < KD2; ++k) c += X2(i, k) * Y2(k, j);
        C(i, j) = c;
      }
  } else {
    detail::gemm_packets<true, S, M, KD, KD2, M>({X.data(), Y.data(), X2.data(), Y2.data(), C0.data(), C.data()});
  }
}

// y = y0 + X v, or y = X v when y0 is null (y0 may be y; y must not alias v).
template <typename S, int M, int N>
inline void gemv(const Mat<S, M, N>& X, const Vec<S, N>& v, const std::type_identity_t<Vec<S, M>>* y0,
                 Vec<S, M>& y) noexcept {
  static_assert(is_fixed_dimension<M> && is_fixed_dimension<N>, "gemv: fixed sizes");
  if constexpr (!detail::has_column_packet<S, M>) {
    gemm<S, M, N, 1>(X, v, y0, y);  // a one-column product (Eigen's, without packets)
  } else {
    // All packets of the column at once (the one-column gemm takes two passes of two packets: measured
    // 3% slower in the backward pass); each lane is the same chain as gemm's.
    using P = detail::ColumnPacketOf<S, M>;
    constexpr int PS = detail::size_of<P>;
    constexpr int MP = (M + PS - 1) / PS;
    P acc[MP];
#pragma GCC unroll 16
    for (int p = 0; p < MP; ++p)
      acc[p] = y0 != nullptr ? Eigen::internal::ploadu<P>(y0->data() + detail::packet_row<M, PS>(p)) : Eigen::internal::pset1<P>(S(0));
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) {
      const P b = Eigen::internal::pset1<P>(v(j));
#pragma GCC unroll 16
      for (int p = 0; p < MP; ++p)
        acc[p] = Eigen::internal::pmadd(Eigen::internal::ploadu<P>(X.data() + j * M + detail::packet_row<M, PS>(p)), b, acc[p]);
    }
#pragma GCC unroll 16
    for (int p = 0; p < MP; ++p) Eigen::internal::pstoreu(y.data() + detail::packet_row<M, PS>(p), acc[p]);
  }
}
// y += X v.
template <typename S, int M, int N>
inline void gemv_acc(const Mat<S, M, N>& X, const Vec<S, N>& v, Vec<S, M>& y) noexcept {
  gemv<S, M, N>(X, v, &y, y);
}

namespace detail {
// At = A' in B x B blocks of packets P (B = P's size; Eigen's in-register ptranspose), the last block of
// each direction overlapping the one before (as the columns' packets do).
template <typename P, typename S, int R, int C>
inline void transpose_blocks(const S* A, S* At) noexcept {
  constexpr int B = size_of<P>;
  constexpr int RB = (R + B - 1) / B;
  constexpr int CB = (C + B - 1) / B;
#pragma GCC unroll 8
  for (int bc = 0; bc < CB; ++bc) {
    const int c0 = packet_row<C, B>(bc);
#pragma GCC unroll 8
    for (int br = 0; br < RB; ++br) {
      const int r0 = packet_row<R, B>(br);
      Eigen::internal::PacketBlock<P, B> blk;
#pragma GCC unroll 8
      for (int c = 0; c < B; ++c) blk.packet[c] = Eigen::internal::ploadu<P>(A + (c0 + c) * R + r0);
      Eigen::internal::ptranspose(blk);
#pragma GCC unroll 8
      for (int r = 0; r < B; ++r) Eigen::internal::pstoreu(At + (r0 + r) * C + c0, blk.packet[r]);
    }
  }
}
}  // namespace detail

// At = A' (At must not alias A), in 4 x 4 blocks (AVX; measured faster than 8 x 8 blocks on AVX-512 at
// 14 x 14), else Eigen's transpose.
template <typename S, int R, int C>
inline void transpose(const Mat<S, R, C>& A, Mat<S, C, R>& At) noexcept {
#ifdef EIGEN_VECTORIZE_AVX
  if constexpr (std::is_same_v<S, double> && R >= 4 && C >= 4) {
    detail::transpose_blocks<Eigen::internal::Packet4d, S, R, C>(A.data(), At.data());
    return;
  }
#endif
  At = A.transpose();
}

// V = W's lower triangle mirrored into the upper one (V may be W).
template <typename S, int N>
inline void mirror_lower(const Mat<S, N, N>& W, Mat<S, N, N>& V) noexcept {
  if (&V != &W) V = W;
  for (int j = 1; j < N; ++j)
    for (int i = 0; i < j; ++i) V(i, j) = V(j, i);
}

// In-place LDL' factorisation of a symmetric A = L D L' (L unit lower triangular; only A's lower
// triangle is read), stored negated for the solves: on return A's strict lower triangle holds -L, its
// strict upper triangle the unscaled entries (A(k, i) = L(i, k) D(k), k < i), its diagonal D, and
// neg_inv_d = -1 / D. False when a pivot D(j) is not positive and finite (A not positive definite, or a
// non-finite entry in the lower triangle: NaN reaches a later pivot); A is then partially overwritten.
// Why LDL' and not Cholesky: the pivots' chain of dependent operations has a division but no square
// root, the longest latency of the backward pass's 7 x 7 work. Why negated: the solves' multiply-adds
// then take the factor's entries as they are (negation is exact).
template <typename S, int N>
[[nodiscard]] inline bool ldlt_in_place(Mat<S, N, N>& A, Vec<S, N>& neg_inv_d) noexcept {
  static_assert(is_fixed_dimension<N>, "ldlt_in_place: fixed size");
  for (int j = 0; j < N; ++j) {
    S d = A(j, j);
    for (int k = 0; k < j; ++k) d += A(j, k) * A(k, j);
    if (!(d > S(0)) || !std::isfinite(d)) return false;
    const S neg_inv = S(-1) / d;
    A(j, j) = d;
    neg_inv_d(j) = neg_inv;
    for (int i = j + 1; i < N; ++i) {
      S s = A(i, j);
      for (int k = 0; k < j; ++k) s += A(i, k) * A(k, j);
      A(j, i) = s;
      A(i, j) = s * neg_inv;
    }
  }
  return true;
}

// The same stored form (-L in the strict lower triangle, D on the diagonal, neg_inv_d = -1 / D) of a
// Cholesky factor C = L D^1/2 (its strict upper triangle ignored), e.g. the box QP's masked factor.
template <typename S, int N>
inline void ldlt_from_cholesky(const Mat<S, N, N>& C, Mat<S, N, N>& A, Vec<S, N>& neg_inv_d) noexcept {
  for (int j = 0; j < N; ++j) {
    const S inv = S(1) / C(j, j);
    neg_inv_d(j) = -(inv * inv);
    A(j, j) = C(j, j) * C(j, j);
    for (int i = j + 1; i < N; ++i) A(i, j) = -(C(i, j) * inv);
  }
}

// X = -B (L D L')^-1 for the LDL' factor in ldlt_in_place's form (-L in the strict lower triangle,
// neg_inv_d = -1 / D; the diagonal and the strict upper triangle are ignored), and, when b is given,
// x = -(L D L')^-1 b too:
// Y L' = B by a forward sweep over the columns, then X L = -Y D^-1 by a backward one. X must not alias
// B. Rows and columns of L equal to the identity with the matching columns of B zero give exactly zero
// columns of X (a masked factor, box_qp.hpp).
template <typename S, int M, int N>
inline void negated_spd_solve_right(const Mat<S, N, N>& NL, const Vec<S, N>& neg_inv_d, const Mat<S, M, N>& B,
                                    Mat<S, M, N>& X, const Vec<S, N>* b = nullptr, Vec<S, N>* x = nullptr) noexcept {
  static_assert(is_fixed_dimension<M> && is_fixed_dimension<N>, "negated_spd_solve_right: fixed sizes");
  if constexpr (!detail::has_column_packet<S, M>) {
    // Row r of B (r == M: the vector b), both sweeps, into X (or x).
    for (int r = 0; r <= M; ++r) {
      if (r == M && (b == nullptr || x == nullptr)) break;
      S c[N];
      for (int j = 0; j < N; ++j) {
        S s = r < M ? B(r, j) : (*b)(j);
        for (int k = 0; k < j; ++k) s += c[k] * NL(j, k);
        c[j] = s;
      }
      for (int j = N - 1; j >= 0; --j) {
        S s = c[j] * neg_inv_d(j);
        for (int k = j + 1; k < N; ++k) s += c[k] * NL(k, j);
        c[j] = s;
      }
      for (int j = 0; j < N; ++j) {
        if (r < M) X(r, j) = c[j];
        else (*x)(j) = c[j];
      }
    }
  } else {
    // One packet of rows at a time, both sweeps in registers (N columns of one packet): the rows are
    // independent, so the packets are independent chains the core overlaps, and nothing is stored
    // and reloaded between the sweeps. The vector b is one more such chain, on broadcast packets.
    using P = detail::ColumnPacketOf<S, M>;
    constexpr int PS = detail::size_of<P>;
    constexpr int MP = (M + PS - 1) / PS;
    namespace ei = Eigen::internal;
    const bool with_vector = b != nullptr && x != nullptr;
#pragma GCC unroll 8
    for (int p = 0; p <= MP; ++p) {
      if (p == MP && !with_vector) break;
      const int r0 = p < MP ? detail::packet_row<M, PS>(p) : 0;
      P c[N];
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        P acc = p < MP ? ei::ploadu<P>(B.data() + j * M + r0) : ei::pset1<P>((*b)(j));
#pragma GCC unroll 16
        for (int k = 0; k < j; ++k) acc = ei::pmadd(c[k], ei::pset1<P>(NL(j, k)), acc);
        c[j] = acc;
      }
#pragma GCC unroll 16
      for (int j = N - 1; j >= 0; --j) {
        P acc = ei::pmul(c[j], ei::pset1<P>(neg_inv_d(j)));
#pragma GCC unroll 16
        for (int k = j + 1; k < N; ++k) acc = ei::pmadd(c[k], ei::pset1<P>(NL(k, j)), acc);
        c[j] = acc;
      }
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        if (p < MP) ei::pstoreu(X.data() + j * M + r0, c[j]);
        else (*x)(j) = ei::pfirst(c[j]);
      }
    }
  }
}

}  // namespace retro::ddp::kernels

#pragma GCC diagnostic pop

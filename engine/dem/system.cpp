#include "engine/dem/system.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>
#if defined(__x86_64__) && defined(__GNUC__)
// The distance test's lane masks and AVX-512 lanes (find_touching_wide, find_touching_8). GCC
// 12's AVX-512 intrinsics pass an undefined vector as the unused merge source, which its
// -Wmaybe-uninitialized reports inside the header (GCC bug 105593, fixed in 13): ignored for
// the header's own lines only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop
#endif

#include "engine/dem/contact/normal.h"
#include "engine/dem/geometry.h"
#include "engine/dem/pair_law.h"

namespace segscale::dem {
using namespace detail;  // the pair law (pair_law.h)
namespace {

// i rounded to the nearest multiple of a cache line's doubles, at most n (n for i >= n):
// where a range or part of the particles starts, so that no line of a column (each starts a
// line: Particles) holds two ranges' particles, which both threads wrote, each write taking
// the line from the other core: two threads 1.029x with these bounds against the same
// aligned columns split anywhere (paper L2, 10 paired rounds, 10 won; AMD EPYC VM whose two
// vCPUs are 180 ns apart, a line's one-way trip).
std::size_t on_line(std::size_t i, std::size_t n) {
  constexpr std::size_t k = core::kCacheLine / sizeof(double);
  return i >= n ? n : std::min(n, (i + k / 2) / k * k);
}

// The touching pairs of a run of list rows, gathered into contiguous arrays (one range's
// scratch, inside System::batch_): the pair loop runs the contact law over them as one loop
// with no branches and no indirection, which the compiler vectorises (two contacts per
// instruction with SSE2, four with AVX2). One contact at a time, the CPU waited on each
// contact's chain of square roots and divisions: inlining the law into that loop cut 14 % of
// its instructions (callgrind) and none of its time. kSize keeps the arrays within L1.
struct ContactBatch {
  static constexpr std::size_t kSize = 128;
  // clang-format off
  enum Field {
    kDx, kDy, kDz, kR2, kRi, kRj, kImSum, kDvx, kDvy, kDvz, kOx, kOy, kOz, kHx, kHy, kHz,  // in
    kFx, kFy, kFz, kCx, kCy, kCz, kOverlap,                                              // out
    kFields
  };
  // clang-format on
  // One buffer, field after field: every array is the base plus a constant, which is what lets
  // GCC prove they never overlap (it ignores __restrict on local pointers and gives up after
  // ten run-time alias checks).
  double* base;
  std::int32_t *k, *i, *j;
  ContactBatch(core::LineVector<double>& buf, core::LineVector<std::int32_t>& idx) {
    buf.resize(kFields * kSize), idx.resize(3 * kSize);
    base = buf.data(), k = idx.data(), i = k + kSize, j = i + kSize;
  }
  double* operator[](Field f) const { return base + f * kSize; }
};

// A batch's n pairs' motion into the batch (radii, inverse-mass sum, relative velocity and the
// spin term), from the particle arrays or, on more than one thread (mot not null), from the
// packed records of another range's particles (their owner kicks them meanwhile: see
// System::xyzr_): i's where the batch holds ghosts (kGhost), j's where j is outside
// [b, b + own). A function of its own for the reason scatter_forces is: in the pair loop's
// lambda the batch's index arrays were loaded again from the stack for every contact.
template <bool kGhost>
[[gnu::noinline]] void gather_motion(const ContactBatch& a, std::size_t n, const Particles& p,
                                     const double* mot, std::size_t b, std::size_t own) {
  using F = ContactBatch;
  const std::int32_t *ii = a.i, *jj = a.j;
  auto put = [&](std::size_t q, const Motion& mi, const Motion& mj) {
    const PairMotion m = pair_motion(mi, mj);
    a[F::kRi][q] = mi.r, a[F::kRj][q] = mj.r, a[F::kImSum][q] = mi.im + mj.im;
    a[F::kDvx][q] = m.dvx, a[F::kDvy][q] = m.dvy, a[F::kDvz][q] = m.dvz;
    a[F::kOx][q] = m.ox, a[F::kOy][q] = m.oy, a[F::kOz][q] = m.oz;
  };
  // One loop for one thread and one for more, the test outside them: one loop for both cost
  // one thread 3.2 % more instructions (callgrind, paper L2).
  if (!mot) {
    for (std::size_t q = 0; q < n; ++q)
      put(q, motion_of(p, std::size_t(ii[q])), motion_of(p, std::size_t(jj[q])));
    return;
  }
  for (std::size_t q = 0; q < n; ++q) {
    const auto i = std::size_t(ii[q]), j = std::size_t(jj[q]);
    const Motion mi = kGhost ? motion_of(mot + 8 * i) : motion_of(p, i);
    put(q, mi, kGhost || j - b < own ? motion_of(p, j) : motion_of(mot + 8 * j));
  }
}

// A batch's n pairs' forces and torques added to their particles, in the batch's order (the
// sums are then those of a loop that does everything per pair): i gets f and ri c, j gets -f
// and rj c. j's only where the batch holds ghosts (kGhost: i is another range's) or j is
// within [b, b + own); else j's range adds it, as its ghost. A function of its own, with the
// arrays as __restrict parameters and the histories written back by a loop of their own:
// inside the pair loop's lambda GCC kept the force arrays' addresses on the stack and loaded
// them again for every contact (12 of its 40 loads).
template <bool kTangential, bool kGhost>
[[gnu::noinline]] void scatter_forces(const ContactBatch& a, std::size_t n, std::size_t b,
                                      std::size_t own, double* __restrict fx, double* __restrict fy,
                                      double* __restrict fz, double* __restrict tx,
                                      double* __restrict ty, double* __restrict tz) {
  using F = ContactBatch;
  const std::int32_t *ii = a.i, *jj = a.j;
  for (std::size_t q = 0; q < n; ++q) {
    const auto i = std::size_t(ii[q]), j = std::size_t(jj[q]);
    const double ri = a[F::kRi][q], rj = a[F::kRj][q];
    const double fxi = a[F::kFx][q], fyi = a[F::kFy][q], fzi = a[F::kFz][q];
    const double cx = a[F::kCx][q], cy = a[F::kCy][q], cz = a[F::kCz][q];
    if constexpr (!kGhost) {
      if constexpr (kTangential) tx[i] += ri * cx, ty[i] += ri * cy, tz[i] += ri * cz;
      fx[i] += fxi, fy[i] += fyi, fz[i] += fzi;
    }
    if (kGhost || j - b < own) {
      fx[j] -= fxi, fy[j] -= fyi, fz[j] -= fzi;
      if constexpr (kTangential) tx[j] += rj * cx, ty[j] += rj * cy, tz[j] += rj * cz;
    }
  }
}

// On x86-64 the batch loop is compiled three times, for the baseline (SSE2, two contacts per
// instruction), AVX2 (four) and AVX-512F (eight), and the loader picks the one the CPU runs (an
// ifunc), so a portable build still uses the wider registers: AVX2 5 % on the paper cell (AMD
// EPYC VM), AVX-512F 2 % more in the dense sheared bed (Intel Xeon VM, 14 paired rounds, 9
// won). Not FMA (-ffp-contract=off, engine/CMakeLists.txt): fused multiply-adds round
// differently, and a run must give the same bits on every x86-64 machine (the AVX-512F
// clones end in the AVX2 ones' state hash).
// Not under ThreadSanitizer, whose runtime is not set up yet when the loader runs the
// resolver (it crashed there).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__)
#define SEGSCALE_X86_MULTIVERSION 1  // also the distance test's own choice (find_touching)
#define SEGSCALE_SIMD_CLONES [[gnu::target_clones("avx512f", "avx2", "default")]]
#else
#define SEGSCALE_SIMD_CLONES
#endif

// The contact law over a batch's n pairs: forces, torque factors and updated histories into
// the batch's own arrays, and each pair's overlap in metres (see overlap_record). The
// damping rule is a template argument: a run-time choice inside the loop stops GCC 12
// vectorising it.
template <bool kTangential, bool kPerEffectiveMass>
SEGSCALE_SIMD_CLONES void batch_contacts(double* __restrict a, std::size_t n, const ContactLaw& law,
                                         double dt) {
  using F = ContactBatch;
  constexpr std::size_t S = F::kSize;
  const ContactLaw lw = law;  // a local copy: the stores below cannot alias it
  for (std::size_t q = 0; q < n; ++q) {
    const double r = std::sqrt(a[F::kR2 * S + q]);
    const double ri = a[F::kRi * S + q], rj = a[F::kRj * S + q];
    const PairMotion m{a[F::kDvx * S + q], a[F::kDvy * S + q], a[F::kDvz * S + q],
                       a[F::kOx * S + q],  a[F::kOy * S + q],  a[F::kOz * S + q]};
    double f[3], c[3], cn, ct;
    damping<kPerEffectiveMass>(lw, 1.0 / a[F::kImSum * S + q], cn, ct);
    contact_force<kTangential>(a[F::kDx * S + q], a[F::kDy * S + q], a[F::kDz * S + q], r, ri, rj,
                               cn, ct, m, lw, dt, a[F::kHx * S + q], a[F::kHy * S + q],
                               a[F::kHz * S + q], f, c);
    a[F::kFx * S + q] = f[0], a[F::kFy * S + q] = f[1], a[F::kFz * S + q] = f[2];
    a[F::kCx * S + q] = c[0], a[F::kCy * S + q] = c[1], a[F::kCz * S + q] = c[2];
    a[F::kOverlap * S + q] = ri + rj - r;
  }
}

// The largest of mo and a batch's overlaps as fractions of their pairs' smaller diameters (the
// blow-up guard's figure), bit for bit. The law is bound by the divider (eight divisions and
// three square roots a contact, one division per lane per cycle or two): the fraction's own
// division cost it 8 % of its time (TSC timers, paper L2). Here a vectorised test, by
// multiplication, finds whether any pair could beat mo; only then are the fractions divided,
// which is once or twice a step once mo has grown. The test is conservative: a quotient above
// mo means ov > mo d (1 - 2^-53), and mo d (1 - 1e-12) rounds below that.
SEGSCALE_SIMD_CLONES double overlap_record(const double* __restrict a, std::size_t n, double mo) {
  using F = ContactBatch;
  constexpr std::size_t S = F::kSize;
  const double* ov = a + F::kOverlap * S;
  const double *ri = a + F::kRi * S, *rj = a + F::kRj * S;
  const double t = mo * (1 - 1e-12);
  long beats = 0;  // an integer or-reduction, which GCC vectorises (a max of doubles it does not)
  for (std::size_t q = 0; q < n; ++q) beats |= ov[q] > t * (2 * std::min(ri[q], rj[q]));
  if (beats == 0) return mo;
  for (std::size_t q = 0; q < n; ++q) mo = std::max(mo, ov[q] / (2 * std::min(ri[q], rj[q])));
  return mo;
}

// Four doubles in one register (two SSE2 registers in the baseline build), and its lanes'
// comparison results.
typedef double V4 __attribute__((vector_size(32)));
typedef std::int64_t V4m __attribute__((vector_size(32)));
typedef std::int32_t V4i __attribute__((vector_size(16)));

// The four-wide distance test's left-pack: for a mask m of touching lanes (bit q: lane q),
// those lanes in descending order (the order the list is walked), then don't-cares; and the
// touched flags' four bytes for m.
struct LanePack {
  std::int64_t lanes[16][4];
  std::int32_t lanes32[16][4];
  std::uint32_t flag_bytes[16];
};
constexpr LanePack make_lane_pack() {
  LanePack t{};
  for (int m = 0; m < 16; ++m) {
    int c = 0;
    for (int q = 3; q >= 0; --q) {
      if (!(m >> q & 1)) continue;
      t.lanes[m][c] = q, t.lanes32[m][c] = q, ++c;
      t.flag_bytes[m] |= 1u << (8 * q);
    }
  }
  return t;
}
alignas(64) constexpr LanePack kLanePack = make_lane_pack();

// The distance test over list entries [k0, k) (owner[k] and partner[k] the pair), from the last
// down (the pair loop runs the list backwards: see System::bounds_), appending each touching
// pair's index, separation and squared distance to the batch from slot n until it is full. A
// separated pair's tangential history is zeroed. Returns the entry it stopped before (k0 when
// it finished).
// Each particle's x, y, z and radius come from one line of the packed copy
// (System::pack_positions). With AVX-512, find_touching_8 takes the entries eight at a time
// first, then, with AVX2, find_touching_wide four at a time; their arithmetic is this loop's,
// operation for operation (min_image by the same comparisons and one subtraction or addition),
// so the same bits any way. About one entry
// in four touches in a dense sheared cell: the touching lanes of a group are packed into the
// batch together, with no branch per lane.
template <bool kTangential>
[[gnu::always_inline]] inline std::int32_t find_touching_in(
    std::int32_t k0, std::int32_t k, const std::int32_t* __restrict owner,
    const std::int32_t* __restrict partner, const double* __restrict xyzr, double L, double W,
    double* __restrict hx, double* __restrict hy, double* __restrict hz,
    std::uint8_t* __restrict touched, double* __restrict a, std::int32_t* __restrict idx,
    std::size_t& n_io) {
  using F = ContactBatch;
  constexpr std::size_t S = F::kSize;
  std::size_t n = n_io;
  // One entry whose test is done: clears a history that ended (touched[k] says which pairs
  // may have one), appends a touching pair.
  auto settle = [&](std::int32_t e, double dx, double dy, double dz, double r2, bool touch) {
    if constexpr (kTangential) {
      if (!(touch | (touched[e] != 0))) return;
      touched[e] = touch;
      if (!touch) {
        hx[e] = hy[e] = hz[e] = 0;
        return;
      }
    } else {
      if (!touch) return;
    }
    idx[n] = e, idx[S + n] = owner[e], idx[2 * S + n] = partner[e];
    a[F::kDx * S + n] = dx, a[F::kDy * S + n] = dy, a[F::kDz * S + n] = dz;
    a[F::kR2 * S + n] = r2;
    ++n;
  };
  // One at a time: every entry (without AVX2), or those the wide tests left: the first
  // ones and those while the batch has room for fewer than four.
  for (; k > k0 && n < S; --k) {
    const std::int32_t e = k - 1;
    const double* pi = xyzr + 4 * std::size_t(owner[e]);
    const double* pj = xyzr + 4 * std::size_t(partner[e]);
    const double dx = min_image(pi[0] - pj[0], L), dy = min_image(pi[1] - pj[1], W);
    const double dz = pi[2] - pj[2], rs = pi[3] + pj[3];
    const double r2 = dx * dx + dy * dy + dz * dz;
    settle(e, dx, dy, dz, r2, r2 < rs * rs);
  }
  n_io = n;
  return k;
}

#ifdef SEGSCALE_X86_MULTIVERSION
// The wide tests' pairs that parted, whose histories end: among lanes entries first .. first +
// lanes - 1, those whose touched byte (had, in memory order) was set and is not now.
inline void clear_parted(int lanes, std::uint64_t had, std::uint64_t now, std::int32_t first,
                         double* __restrict hx, double* __restrict hy, double* __restrict hz) {
  for (int b = 0; b < lanes; ++b) {
    if ((had >> (8 * b) & 0xff) != 0 && !(now >> (8 * b) & 0xff)) {
      const std::int32_t e = first + b;
      hx[e] = hy[e] = hz[e] = 0;
    }
  }
}

// The four-wide part of find_touching_in (AVX2 only: in SSE2 registers the same code ran 2.3x
// slower than scalar): groups of four entries, one per lane, four particles' loads transposed
// into the lanes' x, y, z and r, while the batch has room for four; the scalar loop finishes.
// A function of its own with the AVX2 target, so that it may use the AVX2 instructions GCC's
// vector extensions do not reach (a lane mask in one instruction, not eight). Its parameters
// are find_touching_in's, repeated one by one as __restrict pointers on purpose: gathered in a
// struct, GCC would no longer treat them as unaliased (it ignores __restrict on members).
template <bool kTangential>
[[gnu::target("avx2"), gnu::always_inline]] inline std::int32_t find_touching_wide(
    std::int32_t k0, std::int32_t k, const std::int32_t* __restrict owner,
    const std::int32_t* __restrict partner, const double* __restrict xyzr, double L, double W,
    double* __restrict hx, double* __restrict hy, double* __restrict hz,
    std::uint8_t* __restrict touched, double* __restrict a, std::int32_t* __restrict idx,
    std::size_t& n_io) {
  using F = ContactBatch;
  constexpr std::size_t S = F::kSize;
  std::size_t n = n_io;
  // (Lambdas take and give vectors by reference: by value they would change the baseline
  // build's calling convention, which GCC warns of.)
  auto load4 = [xyzr](std::int32_t q, V4& v) {
    __builtin_memcpy(&v, xyzr + 4 * std::size_t(q), sizeof v);
  };
  // Rows (x, y, z, r) of particles q[0..3] into the lanes of x, y, z and r.
  auto transpose = [&](const std::int32_t* q, V4& x, V4& y, V4& z, V4& r) {
    V4 p0, p1, p2, p3;
    load4(q[0], p0), load4(q[1], p1), load4(q[2], p2), load4(q[3], p3);
    const V4 t0 = __builtin_shuffle(p0, p1, V4m{0, 4, 2, 6});  // x0 x1 z0 z1
    const V4 t1 = __builtin_shuffle(p0, p1, V4m{1, 5, 3, 7});  // y0 y1 r0 r1
    const V4 t2 = __builtin_shuffle(p2, p3, V4m{0, 4, 2, 6});
    const V4 t3 = __builtin_shuffle(p2, p3, V4m{1, 5, 3, 7});
    x = __builtin_shuffle(t0, t2, V4m{0, 1, 4, 5}), z = __builtin_shuffle(t0, t2, V4m{2, 3, 6, 7});
    y = __builtin_shuffle(t1, t3, V4m{0, 1, 4, 5}), r = __builtin_shuffle(t1, t3, V4m{2, 3, 6, 7});
  };
  auto wrap = [](V4& d, double box) {
    const V4 h = V4{} + 0.5 * box;
    d = d > h ? d - box : (d < -h ? d + box : d);
  };
  for (; k - 4 >= k0 && n + 4 <= S; k -= 4) {
    V4 xi, yi, zi, ri, xj, yj, zj, rj;
    transpose(owner + (k - 4), xi, yi, zi, ri);
    transpose(partner + (k - 4), xj, yj, zj, rj);
    V4 dx = xi - xj, dy = yi - yj;
    wrap(dx, L), wrap(dy, W);
    const V4 dz = zi - zj;
    const V4 rs = ri + rj;
    const V4 r2 = dx * dx + dy * dy + dz * dz;
    const V4m touch = r2 < rs * rs;
    std::uint32_t had = 0;
    if constexpr (kTangential) {
      __builtin_memcpy(&had, touched + (k - 4), sizeof had);
      // The group's history lines, which the batch's gather reads some 500 entries later: in
      // a dense bed nearly every line of the histories holds a contact's, and their loads took
      // two thirds of the pair loop's time outside its four functions (perf). Unconditional: one
      // lane in four touches, and a prefetch only for groups that touch lost 9 % to the branch. One
      // thread +1.6 to 2.0 % (7/8 twice), two threads +1.3 % (7/8).
      __builtin_prefetch(hx + (k - 4)), __builtin_prefetch(hy + (k - 4));
      __builtin_prefetch(hz + (k - 4));
    }
    const int m = _mm256_movemask_pd(reinterpret_cast<__m256d>(touch));
    // settle()'s work for the four lanes with no branch per lane, nor per group: the touching
    // ones packed to the front of each vector (in settle()'s order) and stored at slot n, n +=
    // their count. In a dense sheared bed one entry in four touches (2.7 contacts a particle,
    // paper L2), at random along the list: one lane at a time, settle()'s tests were
    // mispredicted about that often, and the distance test took 2.3 times as long as in a
    // dilute bed; packed, one thread ran 10 % faster, and 10 % more without the test that
    // skipped a group with no contact (3 in 10 groups here). In the popped, dilute bed (0.1
    // contacts a particle) that test saved 13 %; a production run shears a dense bed.
    if constexpr (kTangential) {
      const std::uint32_t now = kLanePack.flag_bytes[m];
      if (__builtin_expect((had & ~now) != 0, 0)) clear_parted(4, had, now, k - 4, hx, hy, hz);
      __builtin_memcpy(touched + (k - 4), &now, sizeof now);
    }
    V4m lanes;
    V4i lanes32, own, par;
    __builtin_memcpy(&lanes, kLanePack.lanes[m], sizeof lanes);
    __builtin_memcpy(&lanes32, kLanePack.lanes32[m], sizeof lanes32);
    __builtin_memcpy(&own, owner + (k - 4), sizeof own);
    __builtin_memcpy(&par, partner + (k - 4), sizeof par);
    const V4i ev = V4i{k - 4, k - 3, k - 2, k - 1};
    auto put = [&](void* dst, const auto& v) { __builtin_memcpy(dst, &v, sizeof v); };
    put(idx + n, __builtin_shuffle(ev, lanes32));
    put(idx + S + n, __builtin_shuffle(own, lanes32));
    put(idx + 2 * S + n, __builtin_shuffle(par, lanes32));
    put(a + F::kDx * S + n, __builtin_shuffle(dx, lanes));
    put(a + F::kDy * S + n, __builtin_shuffle(dy, lanes));
    put(a + F::kDz * S + n, __builtin_shuffle(dz, lanes));
    put(a + F::kR2 * S + n, __builtin_shuffle(r2, lanes));
    n += std::size_t(__builtin_popcount(unsigned(m)));
  }
  n_io = n;
  return k;
}
// The eight-wide part of find_touching_in (AVX-512: F for the 512-bit lanes and their masks,
// VL for the index vectors' left-pack, BMI2 for the touched flags), ahead of the four-wide
// one: the same arithmetic lane for lane (min_image by the same comparisons, one subtraction
// or addition, no fused multiply-add), so the same bits. Lane q holds entry k - 1 - q (the
// loop's descending order), so that the touching lanes, packed to the front in lane order
// by one compress per field, come in settle()'s order.
#define SEGSCALE_AVX512_TEST gnu::target("avx512f,avx512vl,avx512dq,bmi2,avx2")
// (Functions, not lambdas, for the vectors: a lambda does not take its caller's target.)
// Rows (x, y, z, r) of particles e[0], e[-1], ..., e[-7] into the lanes of x, y, z and r:
// rows q and q + 4 share a register, then two unpacks and two two-source permutes a field.
[[SEGSCALE_AVX512_TEST, gnu::always_inline]] inline void transpose8(const double* __restrict xyzr,
                                                                    const std::int32_t* e,
                                                                    __m512d& x, __m512d& y,
                                                                    __m512d& z, __m512d& r) {
  __m512d p[4];
  for (int q = 0; q < 4; ++q) {
    const __m256d a = _mm256_loadu_pd(xyzr + 4 * std::size_t(e[-q]));
    const __m256d b = _mm256_loadu_pd(xyzr + 4 * std::size_t(e[-q - 4]));
    p[q] = _mm512_insertf64x4(_mm512_castpd256_pd512(a), b, 1);
  }
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d t0 = _mm512_unpacklo_pd(p[0], p[1]);  // x0 x1 z0 z1 x4 x5 z4 z5
  const __m512d t1 = _mm512_unpackhi_pd(p[0], p[1]);  // y0 y1 r0 r1 y4 y5 r4 r5
  const __m512d t2 = _mm512_unpacklo_pd(p[2], p[3]);  // x2 x3 z2 z3 x6 x7 z6 z7
  const __m512d t3 = _mm512_unpackhi_pd(p[2], p[3]);
  x = _mm512_permutex2var_pd(t0, lo, t2), z = _mm512_permutex2var_pd(t0, hi, t2);
  y = _mm512_permutex2var_pd(t1, lo, t3), r = _mm512_permutex2var_pd(t1, hi, t3);
}
// min_image: d > box/2 ? d - box : (d < -box/2 ? d + box : d).
[[SEGSCALE_AVX512_TEST, gnu::always_inline]] inline __m512d wrap8(__m512d d, double box) {
  const __m512d b = _mm512_set1_pd(box), h = _mm512_set1_pd(0.5 * box);
  const __mmask8 up = _mm512_cmp_pd_mask(d, h, _CMP_GT_OQ);
  const __mmask8 down = _mm512_cmp_pd_mask(d, _mm512_sub_pd(_mm512_setzero_pd(), h), _CMP_LT_OQ);
  const __m512d w = _mm512_mask_sub_pd(d, up, d, b);
  return _mm512_mask_add_pd(w, __mmask8(down & ~up), d, b);
}
// Entries v[k - 8 .. k - 1] in descending order (lane q: v[k - 1 - q]).
[[SEGSCALE_AVX512_TEST, gnu::always_inline]] inline __m256i reversed8(const std::int32_t* v,
                                                                      std::int32_t k) {
  return _mm256_permutevar8x32_epi32(
      _mm256_loadu_si256(reinterpret_cast<const __m256i*>(v + (k - 8))),
      _mm256_setr_epi32(7, 6, 5, 4, 3, 2, 1, 0));
}

template <bool kTangential>
[[SEGSCALE_AVX512_TEST, gnu::always_inline]] inline std::int32_t find_touching_8(
    std::int32_t k0, std::int32_t k, const std::int32_t* __restrict owner,
    const std::int32_t* __restrict partner, const double* __restrict xyzr, double L, double W,
    double* __restrict hx, double* __restrict hy, double* __restrict hz,
    std::uint8_t* __restrict touched, double* __restrict a, std::int32_t* __restrict idx,
    std::size_t& n_io) {
  using F = ContactBatch;
  constexpr std::size_t S = F::kSize;
  std::size_t n = n_io;
  for (; k - 8 >= k0 && n + 8 <= S; k -= 8) {
    __m512d xi, yi, zi, ri, xj, yj, zj, rj;
    transpose8(xyzr, owner + (k - 1), xi, yi, zi, ri);
    transpose8(xyzr, partner + (k - 1), xj, yj, zj, rj);
    const __m512d dx = wrap8(_mm512_sub_pd(xi, xj), L), dy = wrap8(_mm512_sub_pd(yi, yj), W);
    const __m512d dz = _mm512_sub_pd(zi, zj);
    const __m512d rs = _mm512_add_pd(ri, rj);
    const __m512d r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                     _mm512_mul_pd(dz, dz));
    const __mmask8 m = _mm512_cmp_pd_mask(r2, _mm512_mul_pd(rs, rs), _CMP_LT_OQ);
    if constexpr (kTangential) {
      // As in find_touching_wide: the group's history lines for the batch's gather later.
      __builtin_prefetch(hx + (k - 8)), __builtin_prefetch(hy + (k - 8));
      __builtin_prefetch(hz + (k - 8));
      std::uint64_t had;
      __builtin_memcpy(&had, touched + (k - 8), sizeof had);
      // Lane q's flag at byte q, then in memory order (entry k - 8 + b at byte b).
      const std::uint64_t now = __builtin_bswap64(_pdep_u64(m, 0x0101010101010101ull));
      if (__builtin_expect((had & ~now) != 0, 0)) clear_parted(8, had, now, k - 8, hx, hy, hz);
      __builtin_memcpy(touched + (k - 8), &now, sizeof now);
    }
    const __m256i ev =
        _mm256_sub_epi32(_mm256_set1_epi32(k - 1), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(idx + n), _mm256_maskz_compress_epi32(m, ev));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(idx + S + n),
                        _mm256_maskz_compress_epi32(m, reversed8(owner, k)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(idx + 2 * S + n),
                        _mm256_maskz_compress_epi32(m, reversed8(partner, k)));
    _mm512_storeu_pd(a + F::kDx * S + n, _mm512_maskz_compress_pd(m, dx));
    _mm512_storeu_pd(a + F::kDy * S + n, _mm512_maskz_compress_pd(m, dy));
    _mm512_storeu_pd(a + F::kDz * S + n, _mm512_maskz_compress_pd(m, dz));
    _mm512_storeu_pd(a + F::kR2 * S + n, _mm512_maskz_compress_pd(m, r2));
    n += std::size_t(__builtin_popcount(unsigned(m)));
  }
  n_io = n;
  return k;
}
#endif

// The widest distance test asked for (set_distance_test_lanes): 8, 4 or 1 entries at a time,
// of which find_touching takes the widest the CPU has.
std::atomic<int> distance_test_lanes{8};

// The eight-wide test where the CPU has AVX-512 (F, VL, DQ) and BMI2, the four-wide one where
// it has AVX2, else one entry at a time (set_distance_test_lanes). Not under ThreadSanitizer (see
// SEGSCALE_SIMD_CLONES) nor on other compilers and CPUs: the scalar loop there.
#ifdef SEGSCALE_X86_MULTIVERSION
template <bool kTangential>
[[gnu::target("avx2")]] std::int32_t find_touching_avx2(
    std::int32_t k0, std::int32_t k, const std::int32_t* owner, const std::int32_t* partner,
    const double* xyzr, double L, double W, double* hx, double* hy, double* hz,
    std::uint8_t* touched, double* a, std::int32_t* idx, std::size_t& n) {
  k = find_touching_wide<kTangential>(k0, k, owner, partner, xyzr, L, W, hx, hy, hz, touched, a,
                                      idx, n);
  return find_touching_in<kTangential>(k0, k, owner, partner, xyzr, L, W, hx, hy, hz, touched, a,
                                       idx, n);
}
template <bool kTangential>
[[SEGSCALE_AVX512_TEST]] std::int32_t find_touching_avx512(
    std::int32_t k0, std::int32_t k, const std::int32_t* owner, const std::int32_t* partner,
    const double* xyzr, double L, double W, double* hx, double* hy, double* hz,
    std::uint8_t* touched, double* a, std::int32_t* idx, std::size_t& n) {
  k = find_touching_8<kTangential>(k0, k, owner, partner, xyzr, L, W, hx, hy, hz, touched, a, idx,
                                   n);
  k = find_touching_wide<kTangential>(k0, k, owner, partner, xyzr, L, W, hx, hy, hz, touched, a,
                                      idx, n);
  return find_touching_in<kTangential>(k0, k, owner, partner, xyzr, L, W, hx, hy, hz, touched, a,
                                       idx, n);
}
// The widest test the CPU runs, found at the first call (after the CPU's features are known:
// not in a static initialiser, which may run before libgcc has read them).
int widest_distance_test() {
  static const int widest =
      __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
              __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("bmi2")
          ? 8
          : (__builtin_cpu_supports("avx2") ? 4 : 1);
  return widest;
}
template <bool kTangential, class... A>
std::int32_t find_touching(A&&... args) {
  const int lanes =
      std::min(distance_test_lanes.load(std::memory_order_relaxed), widest_distance_test());
  if (lanes == 8) return find_touching_avx512<kTangential>(std::forward<A>(args)...);
  if (lanes == 4) return find_touching_avx2<kTangential>(std::forward<A>(args)...);
  return find_touching_in<kTangential>(std::forward<A>(args)...);
}
#else
template <bool kTangential, class... A>
std::int32_t find_touching(A&&... args) {
  return find_touching_in<kTangential>(std::forward<A>(args)...);
}
#endif

// The neighbour search's inner loop for an ordinary particle of a reordered cell: candidates
// k0 .. k1 - 1 (a run of consecutive particles), each appended to out at m when within the
// cut-off, without a branch (k is always written, m moves on only for a partner: about one
// candidate in six is, so a branch mispredicted at random). A big or sub-stepped candidate
// (flags & 3) owns the pair itself, and two wall particles are never paired. The particle's own
// values come in registers and the arrays as __restrict pointers: as a lambda reading them
// through the System, a candidate took about 54 instructions (callgrind, paper L2).
// Returns how many of the pairs listed touch (kCount: for the ranges' balance, which one range
// does not need; the count is 6 of the loop's 45 instructions).
struct SearchSelf {
  double x, y, z, r;
  std::uint8_t wall;  // the particle's wall bit (kWallBit in rebuild()), or 0
};
// One candidate j against the particle: listed when within the cut-off (and not two wall
// particles), and whether it touches (the balance's count). Both search paths use it.
struct Candidate {
  bool listed, touching;
};
inline Candidate test_candidate(const SearchSelf& self, double xj, double yj, double zj, double rj,
                                std::uint8_t flags_j, double skin, double L, double W) {
  const double dx = min_image(self.x - xj, L);
  const double dy = min_image(self.y - yj, W);
  const double dz = self.z - zj;
  const double rs = self.r + rj, cut = rs + skin;
  const double d2 = dx * dx + dy * dy + dz * dz;
  const bool not_walls = (flags_j & self.wall) == 0;
  return {bool(not_walls & (d2 < cut * cut)), bool(not_walls & (d2 < rs * rs))};
}
template <bool kCount>
inline int scan_run(std::int32_t k0, std::int32_t k1, const SearchSelf& self, double skin, double L,
                    double W, const double* __restrict x, const double* __restrict y,
                    const double* __restrict z, const double* __restrict r,
                    const std::uint8_t* __restrict flags, std::int32_t* __restrict out,
                    std::size_t& m_io) {
  std::size_t m = m_io;
  int touching = 0;
  for (std::int32_t k = k0; k < k1; ++k) {
    const std::uint8_t f = flags[k];
    const Candidate c = test_candidate(self, x[k], y[k], z[k], r[k], f, skin, L, W);
    const bool ok = ((f & 3) == 0) & c.listed;
    out[m] = k;
    m += std::size_t(ok);
    if constexpr (kCount) touching += int(ok & c.touching);
  }
  m_io = m;
  return touching;
}

#ifdef SEGSCALE_X86_MULTIVERSION
// The neighbour search's candidate runs eight at a time (scan_run's test, on AVX-512 CPUs and
// with the eight-wide distance test asked for): eight consecutive candidates' x, y, z and r by
// masked loads (a run is consecutive particles), their flags widened from eight bytes, and
// the listed ones' indices packed to the front by one compress, in the scalar loop's order;
// each lane does test_candidate's operations (min_image by the same comparisons, no fused
// multiply-add), so the list is the same, bit for bit. out must have room for eight entries
// past the run's last (the caller's resize), and flags for eight bytes past the last particle
// (search_flags_ is padded). The search took 34 % less time a rebuild (TSC timers, quick L2,
// one thread: 1.46 to 0.97 million cycles; 47 candidates in 5 runs a particle): the quick
// L2 cell, which rebuilds every 21 steps, 1.068x on one thread and on two (10 paired rounds
// each, all won), the paper L2 cell (every 140) 1.006x and 1.000x.
// Takes a particle's runs [lo[q], hi[q]) together, in order: one call a particle, not one a run
// (the function cannot be inlined into the search, which is not built for AVX-512).
template <bool kCount>
[[SEGSCALE_AVX512_TEST]] int scan_runs_8(const std::int32_t* lo, const std::int32_t* hi, int nr,
                                         const SearchSelf& self, double skin, double L, double W,
                                         const double* __restrict x, const double* __restrict y,
                                         const double* __restrict z, const double* __restrict r,
                                         const std::uint8_t* __restrict flags,
                                         std::int32_t* __restrict out, std::size_t& m_io) {
  std::size_t m = m_io;
  int touching = 0;
  const __m512d sx = _mm512_set1_pd(self.x), sy = _mm512_set1_pd(self.y);
  const __m512d sz = _mm512_set1_pd(self.z), sr = _mm512_set1_pd(self.r);
  const __m512d sk = _mm512_set1_pd(skin);
  // A candidate is listed only if it is ordinary (flags & 3 == 0) and not a second wall.
  const __m512i bad = _mm512_set1_epi64(3 | self.wall);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int q = 0; q < nr; ++q) {
    const std::int32_t k1 = hi[q];
    for (std::int32_t k = lo[q]; k < k1; k += 8) {
      const int left = k1 - k;
      const __mmask8 in = left >= 8 ? __mmask8(0xff) : __mmask8((1u << left) - 1);
      const __m512d xj = _mm512_maskz_loadu_pd(in, x + k), yj = _mm512_maskz_loadu_pd(in, y + k);
      const __m512d zj = _mm512_maskz_loadu_pd(in, z + k), rj = _mm512_maskz_loadu_pd(in, r + k);
      const __m512d dx = wrap8(_mm512_sub_pd(sx, xj), L), dy = wrap8(_mm512_sub_pd(sy, yj), W);
      const __m512d dz = _mm512_sub_pd(sz, zj);
      const __m512d rs = _mm512_add_pd(sr, rj), cut = _mm512_add_pd(rs, sk);
      const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                       _mm512_mul_pd(dz, dz));
      const __m512i f =
          _mm512_cvtepu8_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(flags + k)));
      const __mmask8 ok = __mmask8(in & _mm512_testn_epi64_mask(f, bad) &
                                   _mm512_cmp_pd_mask(d2, _mm512_mul_pd(cut, cut), _CMP_LT_OQ));
      const __m256i idx = _mm256_add_epi32(_mm256_set1_epi32(k), iota);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + m),
                          _mm256_maskz_compress_epi32(ok, idx));
      m += std::size_t(__builtin_popcount(unsigned(ok)));
      if constexpr (kCount) {
        touching += __builtin_popcount(
            unsigned(ok & _mm512_cmp_pd_mask(d2, _mm512_mul_pd(rs, rs), _CMP_LT_OQ)));
      }
    }
  }
  m_io = m;
  return touching;
}
#endif

// The opening half kick and the drift of particles [0, n) (the arrays start at the first):
// v += h f / m, w += h T / I, x += dt v where free (System::free_) is 1; the others (walls, a
// sub-stepped particle) keep their values. Branch-free selects over separate arrays, so that
// GCC vectorises it (four particles per instruction with AVX2).
SEGSCALE_SIMD_CLONES void kick_drift(
    std::size_t n, double h, double dt, const double* __restrict free, const double* __restrict im,
    const double* __restrict ii, const double* __restrict fx, const double* __restrict fy,
    const double* __restrict fz, const double* __restrict tx, const double* __restrict ty,
    const double* __restrict tz, double* __restrict vx, double* __restrict vy,
    double* __restrict vz, double* __restrict wx, double* __restrict wy, double* __restrict wz,
    double* __restrict x, double* __restrict y, double* __restrict z) {
  for (std::size_t i = 0; i < n; ++i) {
    const bool k = free[i] != 0;
    const double m = im[i], q = ii[i];
    const double ux = vx[i] + h * fx[i] * m, uy = vy[i] + h * fy[i] * m, uz = vz[i] + h * fz[i] * m;
    wx[i] = k ? wx[i] + h * tx[i] * q : wx[i];
    wy[i] = k ? wy[i] + h * ty[i] * q : wy[i];
    wz[i] = k ? wz[i] + h * tz[i] * q : wz[i];
    x[i] = k ? x[i] + dt * ux : x[i], y[i] = k ? y[i] + dt * uy : y[i];
    z[i] = k ? z[i] + dt * uz : z[i];
    vx[i] = k ? ux : vx[i], vy[i] = k ? uy : vy[i], vz[i] = k ? uz : vz[i];
  }
}

// Where each of n particles went since the rebuild, for the rebuild test (see needs_rebuild):
// its streamwise displacement ux (on_grid: for the layers' sums) and its squared deviation d2
// from its layer's predicted drift. Vectorised apart from the running per-layer sums.
SEGSCALE_SIMD_CLONES void displacements(std::size_t n, double L, double W,
                                        const double* __restrict x, const double* __restrict y,
                                        const double* __restrict z, const double* __restrict rx,
                                        const double* __restrict ry, const double* __restrict rz,
                                        const std::int32_t* __restrict layer,
                                        const double* __restrict pred, double* __restrict ux,
                                        double* __restrict d2) {
  for (std::size_t i = 0; i < n; ++i) {
    const double u = min_image(x[i] - rx[i], L);
    const double dx = u - pred[layer[i]];
    const double dy = min_image(y[i] - ry[i], W);
    const double dz = z[i] - rz[i];
    ux[i] = on_grid(u), d2[i] = dx * dx + dy * dy + dz * dz;
  }
}

// Particles [0, n)'s packed rows (x, y, z, r): a loop GCC turns into in-register transposes and
// whole-line stores, where one particle at a time stored four doubles apart: paper L2, one
// thread 1.017x and 1.025x (8 paired rounds each, 7 and 8 won), two 1.008x (8, 5 won).
SEGSCALE_SIMD_CLONES void pack_rows(std::size_t n, const double* __restrict x,
                                    const double* __restrict y, const double* __restrict z,
                                    const double* __restrict r, double* __restrict out) {
  for (std::size_t i = 0; i < n; ++i) {
    out[4 * i] = x[i], out[4 * i + 1] = y[i], out[4 * i + 2] = z[i], out[4 * i + 3] = r[i];
  }
}

// What the force pass adds to a free particle besides its contacts, and the closing half kick.
struct BodyForces {
  double gravity_mps2, drag_per_s, kn_npm, gamma_n;
  bool per_effective_mass;  // the dashpot against a plane is gamma_n m, else gamma_n
  bool bottom_plane, lid_plane;
  double lid_plane_z_m, lid_vz_mps;
  double kick_h_s;  // 0: no kick
};

// For particles [0, n) where free is 1 (the arrays start at the first): gravity, the drag (if
// kDrag), the flat backing planes (the bottom one at z = 0 and the lid's; frictionless:
// they only keep grains from slipping through the gaps of the wall-particle layers), and the
// closing half kick with the final force. Each free particle's push on the lid's plane goes
// to lid_f (0 elsewhere). The same operations in the same order as one particle at a time,
// as selects, so that GCC vectorises it.
template <bool kDrag>
SEGSCALE_SIMD_CLONES void body_forces_kick(
    std::size_t n, const BodyForces& bf, const double* __restrict free,
    const double* __restrict mass, const double* __restrict rad, const double* __restrict im,
    const double* __restrict ii, const double* __restrict z, double* __restrict vx,
    double* __restrict vy, double* __restrict vz, double* __restrict wx, double* __restrict wy,
    double* __restrict wz, double* __restrict fx, double* __restrict fy, double* __restrict fz,
    const double* __restrict tx, const double* __restrict ty, const double* __restrict tz,
    double* __restrict lid_f) {
  // Locals, not the struct's members: loads of those in the loop keep GCC from vectorising it.
  const double g = bf.gravity_mps2, drag = bf.drag_per_s, kn = bf.kn_npm, gn = bf.gamma_n;
  const double pem = bf.per_effective_mass ? 1.0 : 0.0, zl = bf.lid_plane_z_m, vl = bf.lid_vz_mps;
  const double h = bf.kick_h_s;
  const bool bottom_plane = bf.bottom_plane, lid_plane = bf.lid_plane, kick = h != 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool k = free[i] != 0;
    const double m = mass[i], r = rad[i], zi = z[i], vzi = vz[i];
    double gx = fx[i], gy = fy[i], gz = fz[i] - m * g;
    if constexpr (kDrag) gx -= m * drag * vx[i], gy -= m * drag * vy[i], gz -= m * drag * vzi;
    const double cn = pem != 0 ? gn * m : gn;
    const bool bottom = bottom_plane & (zi < r);  // & not &&: no branch
    gz = bottom ? gz + normal_force_n(r - zi, vzi, kn, cn) : gz;
    const bool top = lid_plane & (zi + r > zl);
    const double fl = normal_force_n(zi + r - zl, -(vzi - vl), kn, cn);
    gz = top ? gz - fl : gz;
    lid_f[i] = k & top ? fl : 0.0;
    fx[i] = k ? gx : fx[i], fy[i] = k ? gy : fy[i], fz[i] = k ? gz : fz[i];
    const bool kk = k & kick;
    const double a = im[i], q = ii[i];
    vx[i] = kk ? vx[i] + h * gx * a : vx[i], vy[i] = kk ? vy[i] + h * gy * a : vy[i];
    vz[i] = kk ? vzi + h * gz * a : vzi;
    wx[i] = kk ? wx[i] + h * tx[i] * q : wx[i], wy[i] = kk ? wy[i] + h * ty[i] * q : wy[i];
    wz[i] = kk ? wz[i] + h * tz[i] * q : wz[i];
  }
}

}  // namespace

int set_distance_test_lanes(int lanes) {
  const int asked = lanes >= 8 ? 8 : (lanes >= 4 ? 4 : 1);
  distance_test_lanes.store(asked, std::memory_order_relaxed);
#ifdef SEGSCALE_X86_MULTIVERSION
  return std::min(asked, widest_distance_test());
#else
  return 1;
#endif
}

// A max of doubles GCC does not vectorise; a max of their bit patterns as integers it does, and
// for values >= 0 those are in the same order. A NaN counts as 0, as std::max(m, NaN) kept m
// in the loop over particles this replaced: sub-stepped S1, one thread 1.061x (8 paired
// rounds, 8 won), two 1.045x (6, 5 won), the same bits.
SEGSCALE_SIMD_CLONES double speed2_max(std::size_t n, const double* __restrict vx,
                                       const double* __restrict vy, const double* __restrict vz,
                                       const std::int32_t* __restrict fslot,
                                       const std::int32_t* __restrict layer, std::int32_t lid_layer,
                                       double m) {
  std::int64_t best = std::bit_cast<std::int64_t>(m);
  for (std::size_t i = 0; i < n; ++i) {
    const double v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
    const bool counts = (fslot[i] < 0) & (layer[i] != lid_layer) & (v2 == v2);
    best = std::max(best, counts ? std::bit_cast<std::int64_t>(v2) : std::int64_t(0));
  }
  return std::bit_cast<double>(best);
}

void Particles::add(double px, double py, double pz, double r, double density, Role ro,
                    std::uint8_t sp) {
  x.push_back(px), y.push_back(py), z.push_back(pz);
  for (auto* v : {&vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz}) v->push_back(0);
  radius.push_back(r);
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  mass.push_back(m);
  // Walls are infinitely heavy for the contact law (and never integrated as free bodies).
  inv_mass.push_back(is_wall(ro) ? 0.0 : 1.0 / m);
  inv_inertia.push_back(is_wall(ro) ? 0.0 : 1.0 / (0.4 * m * r * r));
  role.push_back(ro);
  species.push_back(sp);
}

System::System(Particles p, double length_m, double width_m, ContactLaw law, double dt_s,
               double gravity_mps2, bool bottom_plane)
    : length_m_(length_m),
      width_m_(width_m),
      law_(law),
      dt_s_(dt_s),
      gravity_(gravity_mps2),
      bottom_plane_(bottom_plane) {
  st_.p = std::move(p);
  double rmin = INFINITY;
  for (double r : st_.p.radius) rmin = std::min(rmin, r);
  // A skin of a tenth of the smallest diameter: rebuilds every few tens of steps in the shear
  // band, while the list stays short (about 1.3x the number of touching pairs).
  st_.skin_m = st_.p.size() ? 0.2 * rmin : 0;
}

void System::initialise() {
  // Cells are sized for the ordinary particles: those up to the 95th percentile radius (plus 5
  // %). A rare big particle (one 6 mm intruder among 1.5 mm grains) searches a wider block of
  // cells itself, so it never inflates the cells, and the cost, of the bulk's search.
  std::vector<double> sorted_r(st_.p.radius.begin(), st_.p.radius.end());
  std::sort(sorted_r.begin(), sorted_r.end());
  const std::size_t n = sorted_r.size();
  st_.r_cell_m = n ? 1.05 * sorted_r[std::min(n - 1, (n * 95) / 100)] : 0;
  rebuild();
  fast_raw_.clear();
  fast_lid_fz_ = 0, fast_overlap_ = 0;
  fast_planes_target_ = nullptr;
  st_.mts_partner.clear(), st_.mts_force.clear();
  // The sub-stepped particles' forces at the start, given in full to their partners too (and
  // taken as the previous step's average, which the first step extrapolates from).
  if (!fast_.empty() && law_.has_tangential())
    fast_forces<true>(dt_s_, dt_s_ / substeps_, 1.0, false);
  else if (!fast_.empty())
    fast_forces<false>(dt_s_, dt_s_ / substeps_, 1.0, false);
  aggregate_fast();
  fast_spill_ = fast_avg_;
  if (law_.has_tangential())
    compute_forces<true>(nullptr, 0);
  else
    compute_forces<false>(nullptr, 0);
  finish_fast(nullptr);
}

// The list stays valid while no pair has closed the skin: |dr_i - dr_j| < skin for every pair
// (dr: displacement since the rebuild). Testing max |dr| < skin/2 is the usual sufficient
// condition, but in a shear cell the grains under the lid all travel at nearly u0, so it fires
// every few steps although neighbours hardly move relative to each other. Here each horizontal
// layer (at least a cut-off thick, so ordinary pairs span adjacent layers only) has a reference
// streamwise drift U_a, and dev_i = |dr_i - U_a x|. For i in layer a and j in layer b,
// |dr_i - dr_j| <= dev_i + dev_j + |U_a - U_b| whatever the U are, so the list is valid while
// that bound stays below the skin for a == b, adjacent layers, and the layers a big particle's
// pairs reach. On the quick cell this cuts rebuilds several-fold; it is exact, not a heuristic.
// Because any U gives a valid bound, U_a need not be this step's mean drift (which would take
// a second pass over the particles): it is the mean drift of the last step extrapolated by one
// step, and the deviations are measured against it while step() moves the particles.
bool System::needs_rebuild() {
  const std::size_t n = st_.p.size();
  if (n == 0) return false;
  const std::size_t nl = layer_n_.size();
  // Per-range partials combined (exact sums, see on_grid, and maxima: the same for any split).
  // Only the layers a range's particles are in (a few: they come layer by layer) and the
  // lid's group, if it has lid particles, are read: the others hold +0, which would not change
  // a sum (none of these sums is -0) nor a maximum. On two threads most of the ranges' arrays
  // were written on the other core, and reading all of them took about 1.2 us a step.
  auto& sum = layer_total_sum_;
  auto& md = layer_total_dev_;
  sum.assign(nl, 0.0), md.assign(nl, 0.0);
  const std::size_t lid = nl - 1;
  for (std::size_t t = 0; t < range_out_.size(); ++t) {
    const auto& st = range_out_[t].layer_sum;
    const auto& dt = range_out_[t].layer_dev;
    for (std::int32_t a = range_out_[t].layer_span[0]; a <= range_out_[t].layer_span[1];
         ++a) {  // none if empty
      sum[std::size_t(a)] += st[std::size_t(a)];
      md[std::size_t(a)] = std::max(md[std::size_t(a)], dt[std::size_t(a)]);
    }
    if (!lid_idx_[t].empty()) sum[lid] += st[lid], md[lid] = std::max(md[lid], dt[lid]);
  }
  for (auto& v : md) v = std::sqrt(v);
  // The layers' sums are exact (so the same for any split) only below 2^21 m (on_grid). Every
  // |u| of group a is at most |U_a| + md[a], so no partial sum of it exceeds n_a (|U_a| +
  // md[a]); a rebuild, which sets every u to 0, comes before that reaches 2^20. Only a group
  // of more than 2^21 / L particles (2.1e6 in a 1 m cell) can get there at all (grid_guard_).
  bool rebuild = false;
  for (std::size_t a = 0; a < nl && grid_guard_ && !rebuild; ++a)
    rebuild = layer_n_[a] * (std::abs(layer_pred_[a]) + md[a]) >= 0x1p20;
  const double skin = st_.skin_m;
  auto closes = [&](int a, int b) {
    return md[a] + md[b] + std::abs(layer_pred_[a] - layer_pred_[b]) >= skin;
  };
  const int ng = int(nl) - 1;  // geometric layers; the last index is the lid
  for (int a = 0; a < ng && !rebuild; ++a) {
    rebuild = closes(a, a) || (a + 1 < ng && closes(a, a + 1));
  }
  if (lid_lo_ <= lid_hi_) {
    for (int b = std::max(0, lid_lo_ - 1); b <= std::min(ng - 1, lid_hi_ + 1) && !rebuild; ++b) {
      rebuild = closes(ng, b);
    }
  }
  for (const auto& [i, reach] : big_) {
    if (rebuild) break;
    const int a = layer_[i];
    for (int b = std::max(0, a - reach); b <= std::min(ng - 1, a + reach) && !rebuild; ++b) {
      rebuild = closes(a, b);
    }
    rebuild = rebuild || (lid_lo_ <= a + reach && a - reach <= lid_hi_ && closes(a, ng));
  }
  rebuild = rebuild || (!fast_.empty() && fast_pairs_close(md));
  // This step's mean drifts, and the prediction for the next step (a rebuild resets them).
  for (std::size_t a = 0; a < nl; ++a) {
    const double u = layer_n_[a] ? sum[a] / layer_n_[a] : 0.0;
    st_.drift_du_m[a] = u - st_.drift_u_m[a];
    st_.drift_u_m[a] = u;
    layer_pred_[a] = u + st_.drift_du_m[a];
  }
  return rebuild;
}

std::pair<double, double> System::column_range(std::span<const double> v) {
  std::array<double, kWorkParts> lo, hi;
  run_equal_parts(v.size(), kWorkParts, [&](int t, std::size_t b, std::size_t e) {
    double l = INFINITY, h = -INFINITY;
    for (std::size_t i = b; i < e; ++i) l = std::min(l, v[i]), h = std::max(h, v[i]);
    lo[std::size_t(t)] = l, hi[std::size_t(t)] = h;
  });
  double l = INFINITY, h = -INFINITY;
  for (std::size_t t = 0; t < lo.size(); ++t) l = std::min(l, lo[t]), h = std::max(h, hi[t]);
  return {l, h};
}

void System::assign_layers() {
  const auto& p = st_.p;
  const std::size_t n = p.size();
  layer_.resize(n);
  big_.clear();
  // The per-particle passes run on the threads (part of the rebuild's serial time on two
  // threads before); min, max and counts do not depend on the split.
  const auto [zmin, zmax] = column_range(st_.ref_z);
  layer_dz_m_ = 2 * st_.r_cell_m + st_.skin_m;
  const double extent = (zmax - zmin) / layer_dz_m_;
  const int nl = std::isfinite(extent) && extent < 1e5 && layer_dz_m_ > 0 ? int(extent) + 1 : 1;
  std::array<int, kWorkParts> part_lid_lo, part_lid_hi;
  layer_part_n_.assign(std::size_t(kWorkParts) * std::size_t(nl + 1), 0);
  run_equal_parts(n, kWorkParts, [&](int t, std::size_t b, std::size_t e) {
    int lo = nl, hi = -1;
    int* count = &layer_part_n_[std::size_t(t) * std::size_t(nl + 1)];
    for (std::size_t i = b; i < e; ++i) {
      const double f = (st_.ref_z[i] - zmin) / layer_dz_m_;
      layer_[i] = f > 0 && f < nl ? std::int32_t(f) : (f >= nl ? nl - 1 : 0);
      if (p.role[i] == Role::kTopWall) {
        // The lid is rigid: its particles never move relative to each other, so they form a
        // group of their own (U = the lid's drift, dev = 0 but for rounding), tested against
        // the geometric layers its pairs reach. Mixed into a layer of grains, the lid's slip
        // over the grains below it would count as scatter within the layer.
        lo = std::min(lo, int(layer_[i])), hi = std::max(hi, int(layer_[i]));
        layer_[i] = nl;
      }
      ++count[layer_[i]];
    }
    part_lid_lo[std::size_t(t)] = lo, part_lid_hi[std::size_t(t)] = hi;
  });
  lid_lo_ = nl, lid_hi_ = -1;
  for (std::size_t t = 0; t < part_lid_lo.size(); ++t)
    lid_lo_ = std::min(lid_lo_, part_lid_lo[t]), lid_hi_ = std::max(lid_hi_, part_lid_hi[t]);
  layer_n_.assign(nl + 1, 0);
  for (std::size_t t = 0; t < std::size_t(kWorkParts); ++t) {
    for (int a = 0; a <= nl; ++a)
      layer_n_[std::size_t(a)] += layer_part_n_[t * std::size_t(nl + 1) + std::size_t(a)];
  }
  // |u| <= L / 2 (the minimum image): below this, no layer's sum can leave on_grid's exact range.
  grid_guard_ = *std::max_element(layer_n_.begin(), layer_n_.end()) * 0.5 * length_m_ >= 0x1p20;
  for (std::size_t i = 0; i < n; ++i) {
    if (p.radius[i] > st_.r_cell_m && p.role[i] != Role::kTopWall) {
      const int reach = int(std::ceil((p.radius[i] + st_.r_cell_m + st_.skin_m) / layer_dz_m_));
      big_.emplace_back(std::int32_t(i), reach);
    }
  }
  // Drifts from the state when they fit these layers (a restored run goes on with the same
  // predictions), zero otherwise (right after a rebuild; any prediction keeps the test exact).
  const auto groups = std::size_t(nl) + 1;  // the lid is the last group
  if (st_.drift_u_m.size() != groups || st_.drift_du_m.size() != groups) {
    st_.drift_u_m.assign(groups, 0), st_.drift_du_m.assign(groups, 0);
  }
  layer_pred_.resize(groups);
  for (std::size_t a = 0; a < groups; ++a) layer_pred_[a] = st_.drift_u_m[a] + st_.drift_du_m[a];
}

void System::balance_ranges(bool work_known) {
  const std::size_t n = st_.p.size();
  const auto nt = std::size_t(threads_);
  // The work model misjudges a range's time (contacts of the sheared and the resting parts
  // cost differently, and a shared machine's vCPUs do not run alike: one ran 40 % slower than
  // the other for whole runs here), so each share moves halfway towards what the range's
  // measured speed since the last balance (its median step: see RangeTime) would have needed
  // for equal times. The split changes no result (see bounds_), only how long the threads
  // wait for each other.
  if (share_.size() != nt) {
    share_.assign(nt, 1.0 / double(nt));
    range_s_.assign(nt, {});
  }
  std::vector<double> step_s(nt, 0.0);  // each range's median step since the last balance
  bool timed = nt > 1;
  for (std::size_t t = 0; t < nt && timed; ++t) {
    timed = range_s_[t].n > 0 && (step_s[t] = range_s_[t].median()) > 0;
  }
  if (timed) {
    std::vector<double> speed(nt);
    double total = 0;
    for (std::size_t t = 0; t < nt; ++t) total += speed[t] = share_[t] / step_s[t];
    // Each share at least a tenth of an even one: a thread descheduled for a while (a shared
    // machine) must not starve its range for good.
    double sum = 0;
    for (std::size_t t = 0; t < nt; ++t) {
      share_[t] = std::max(0.5 * share_[t] + 0.5 * speed[t] / total, 0.1 / double(nt));
      sum += share_[t];
    }
    for (auto& f : share_) f /= sum;
  }
  for (auto& r : range_s_) r.n = 0;
  bounds_.assign(nt + 1, n);
  bounds_[0] = 0;
  const auto& nl = st_.list;
  if (nl.start.size() != n + 1 || st_.ref_x.size() != n || nt == 1) {
    for (std::size_t t = 1; t < nt; ++t) bounds_[t] = on_line(n * t / nt, n);
  } else {
    // Work of particle i (kWork*: the sheared upper half of a cell has more contacts per
    // entry). Touching is judged at the positions of the rebuild, which are part of the state;
    // right after a rebuild the rebuild has counted them (the search, or the history transfer:
    // the pairs touching a step before). Any split gives the same results (see bounds_).
    const auto& p = st_.p;
    auto& work = work_;
    if (!work_known) {
      work.assign(n + 1, 0.0);
      run_equal_parts(n, kWorkParts,  // any split: the same
                      [&](int, std::size_t b, std::size_t e) {
                        for (std::size_t i = b; i < e; ++i) {
                          double w = kWorkParticle;
                          for (auto k = nl.start[i]; k < nl.start[i + 1]; ++k) {
                            const std::size_t j = std::size_t(nl.partner[k]);
                            const double dx = min_image(st_.ref_x[i] - st_.ref_x[j], length_m_);
                            const double dy = min_image(st_.ref_y[i] - st_.ref_y[j], width_m_);
                            const double dz = st_.ref_z[i] - st_.ref_z[j];
                            const double rs = p.radius[i] + p.radius[j];
                            w += dx * dx + dy * dy + dz * dz < rs * rs ? kWorkContact : kWorkEntry;
                          }
                          work[i + 1] = w;
                        }
                      });
    }
    for (std::size_t i = 0; i < n; ++i) work[i + 1] += work[i];  // in index order
    std::size_t i = 0;
    double frac = 0;
    for (std::size_t t = 1; t < nt; ++t) {
      frac += share_[t - 1];
      const double target = work[n] * frac;
      while (i < n && work[i] < target) ++i;
      bounds_[t] = on_line(i, n);
    }
  }
  lid_idx_.resize(nt);
  batch_.resize(nt), batch_idx_.resize(nt);
  index_ranges(work_known);
  range_out_.resize(nt);
}

void System::index_ranges(bool entries_known) {
  const auto& nl = st_.list;
  const auto& p = st_.p;
  const std::size_t n = p.size();
  const std::size_t nt = bounds_.size() - 1;
  free_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const bool fast = !fast_slot_.empty() && fast_slot_[i] >= 0;
    free_[i] = !is_wall(p.role[i]) && !fast ? 1.0 : 0.0;
  }
  for (std::size_t t = 0; t < nt; ++t) {
    lid_idx_[t].clear();
    for (std::size_t i = bounds_[t]; i < bounds_[t + 1]; ++i) {
      if (p.role[i] == Role::kTopWall) lid_idx_[t].push_back(std::int32_t(i));
    }
  }
  runs_.assign(nt, {});
  if (nl.start.size() != n + 1) {  // no list yet
    owner_.clear();
    clear_ghosts(nt);
    return;
  }
  if (!entries_known) {
    owner_.resize(nl.partner.size()), row_lo_.resize(n), row_hi_.resize(n);
    touched_.resize(nl.partner.size());
    const bool hist = nl.hx.size() == nl.partner.size();
    run_equal_parts(n, kWorkParts, [&](int, std::size_t b, std::size_t e) {
      fill_owners(b, e, nl.start[e]);
      for (auto k = std::size_t(nl.start[b]); k < std::size_t(nl.start[e]); ++k)
        touched_[k] = hist && has_history(nl, k);
    });
  }
  for (std::size_t t = 0; t < nt; ++t) {
    auto& r = runs_[t];
    r.clear();
    r.push_back(nl.start[bounds_[t]]);
    for (std::size_t i = bounds_[t]; i < bounds_[t + 1]; ++i) {
      if (fast_slot_.empty() || fast_slot_[i] < 0) continue;
      r.push_back(nl.start[i]), r.push_back(nl.start[i + 1]);
    }
    r.push_back(nl.start[bounds_[t + 1]]);
  }
  // Each range's ghosts (see ghosts_): the entries of the other ranges' rows whose partner is
  // its own (any entry, touching or not), by entry, with their histories as they are now. Only
  // the rows whose partners span some of the range's particles (row_lo_, row_hi_) are read:
  // those near its lower boundary, and big particles'.
  clear_ghosts(nt);
  if (nt == 1) return;
  exported_.assign(n, 0);
  const bool hist = nl.hx.size() == nl.partner.size();
  for_ranges([&](int t, std::size_t b, std::size_t e) {
    auto& g = ghosts_[std::size_t(t)];
    for (std::size_t i = 0; i < n; ++i) {
      if (i == b && b < e) {  // its own rows
        i = e - 1;
        continue;
      }
      if (std::size_t(row_hi_[i] + 1) <= b || std::size_t(row_lo_[i]) >= e) continue;
      if (!fast_slot_.empty() && fast_slot_[i] >= 0) continue;  // its sub-steps' pairs
      for (auto k = std::size_t(nl.start[i]); k < std::size_t(nl.start[i + 1]); ++k) {
        const auto j = std::size_t(nl.partner[k]);
        if (j - b >= e - b) continue;
        g.below += i < b;
        g.owner.push_back(std::int32_t(i)), g.partner.push_back(std::int32_t(j));
        g.touched.push_back(touched_[k]);
        if (hist) g.hx.push_back(nl.hx[k]), g.hy.push_back(nl.hy[k]), g.hz.push_back(nl.hz[k]);
      }
    }
    // What the other ranges read of it: its rows that reach beyond it (their ghosts), and its
    // ghosts' partners (their own rows' entries).
    auto& x = export_idx_[std::size_t(t)];
    for (const std::int32_t j : g.partner) exported_[std::size_t(j)] = 1;
    for (std::size_t i = b; i < e; ++i) {
      if (exported_[i] || std::int64_t(row_lo_[i]) < std::int64_t(b) ||
          std::int64_t(row_hi_[i]) >= std::int64_t(e))
        x.push_back(std::int32_t(i));
      exported_[i] = 0;
    }
  });
}

void System::clear_ghosts(std::size_t nt) {
  // The motion records were written for the old lists' exports: pack every particle again.
  packed_ = false;
  export_idx_.resize(nt);
  for (auto& x : export_idx_) x.clear();
  ghosts_.resize(nt);
  for (auto& g : ghosts_) {  // capacity kept: no allocation at a rebuild of the same size
    for (auto* v : {&g.owner, &g.partner}) v->clear();
    for (auto* v : {&g.hx, &g.hy, &g.hz}) v->clear();
    g.touched.clear();
    g.below = 0;
  }
}

void System::set_threads(int n, bool in_turn) {
  threads_ = n < 1 ? 1 : n;
  share_.clear();
  packed_ = false, cur_ = 0;  // the packed copies are sized for the thread count
  claims_ = std::make_unique<Claim[]>(std::size_t(threads_));
  team_.reset();  // its workers first, then the new team's
  team_ = std::make_unique<core::Team>(threads_, in_turn);
  balance_ranges();
}

template <class F>
void System::for_ranges(F&& f) {
  run_ranges(
      threads_, [this](int t) { return bounds_[std::size_t(t)]; }, f);
}

template <class B, class F>
void System::run_ranges(int nr, B&& begin, F&& f) {
  const int nt = threads_;
  if (nt <= 1) {
    for (int t = 0; t < nr; ++t) f(t, begin(t), begin(t + 1));
    return;
  }
  for (int q = 0; q < nt; ++q) {
    const auto front = std::uint64_t(nr * q / nt), end = std::uint64_t(nr * (q + 1) / nt);
    claims_[std::size_t(q)].w.store(front | end << 32, std::memory_order_relaxed);
  }
  // Takes range `front` (from_front) or `end - 1` off block q; -1 when it is empty. The
  // owners of even blocks run them front to back, of odd ones back to front, and a thread that
  // has finished takes from the end of a block its owner reaches last, its partner's (q ^ 1)
  // first: with two threads, both work towards the boundary of their blocks from the far
  // ends, and only the few ranges where they meet change threads between loops. Each range's
  // particles stay in one core's cache from loop to loop (kick, pairs, body forces), where
  // data written on one core and read on the other has to cross between their caches. With
  // the stolen ranges taken from the far end of the other's block, the two-thread kick and
  // body-force passes took 13 and 19 % longer (temporary timers, 3 interleaved runs, paper
  // L2); two threads gained 1 to 7 % (medians of 6 and 10 interleaved rounds).
  auto claim = [this](int q, bool from_front) {
    auto& c = claims_[std::size_t(q)].w;
    std::uint64_t w = c.load(std::memory_order_relaxed);
    for (;;) {
      const std::uint64_t front = w & 0xffffffffu, end = w >> 32;
      if (front >= end) return -1;
      const std::uint64_t next = from_front ? (front + 1) | end << 32 : front | (end - 1) << 32;
      if (c.compare_exchange_weak(w, next, std::memory_order_relaxed))
        return int(from_front ? front : end - 1);
    }
  };
  // Member m owns block nt - 1 - m: the calling thread (member 0) the top one, where the lid's
  // particles are, which it moves between the jobs (drift_lid, once the lid's force is
  // summed); in the other thread's block their lines crossed between the cores every step.
  // Paper L2, two threads, paired rounds: +5.4 %, +4.3 % and +3.8 % (10 of 12, 10 of 10, 10
  // of 10 won) with the vCPUs on separate dies, 0.999 (6 of 12) in a spell with a shared cache.
  auto job = [&](int m) {
    const int q = nt - 1 - m;
    for (int t; (t = claim(q, q % 2 == 0)) >= 0;) f(t, begin(t), begin(t + 1));
    const int partner = q ^ 1;
    if (partner < nt) {
      for (int t; (t = claim(partner, partner % 2 != 0)) >= 0;) f(t, begin(t), begin(t + 1));
    }
    for (int u = 1; u < nt; ++u) {  // then the others' blocks, the next thread's first
      const int v = (q + u) % nt;
      if (v == partner) continue;
      for (int t; (t = claim(v, v % 2 != 0)) >= 0;) f(t, begin(t), begin(t + 1));
    }
  };
  team_->run(job);
}

template <class F>
void System::run_equal_parts(std::size_t n, int parts, F&& f) {
  run_ranges(
      parts, [n, parts](int t) { return on_line(n * std::size_t(t) / std::size_t(parts), n); }, f);
}

void System::permute(const std::vector<std::int32_t>& perm) {
  auto& p = st_.p;
  const std::size_t n = perm.size();
  std::vector<double*> fields;
  for (auto* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz,
                  &p.tx, &p.ty, &p.tz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia})
    fields.push_back(v->data());
  // One field per task, each through its own scratch row (kept between rebuilds).
  permute_tmp_.resize(std::size_t(threads_));
  auto job = [&](int t) {
    auto& tmp = permute_tmp_[std::size_t(t)];
    for (std::size_t f = std::size_t(t); f < fields.size(); f += std::size_t(threads_)) {
      tmp.assign(fields[f], fields[f] + n);
      for (std::size_t k = 0; k < n; ++k) fields[f][k] = tmp[perm[k]];
    }
  };
  team_->run(job);
  auto apply = [&](auto& v) {
    auto tmp = v;
    for (std::size_t k = 0; k < n; ++k) v[k] = tmp[perm[k]];
  };
  apply(p.role);
  apply(p.species);
}

void System::restore(const SystemState& s) {
  st_ = s;
  packed_ = false;
  if (st_.ref_z.size() == st_.p.size()) assign_layers();
  find_fast();
  balance_ranges();
}

void System::rebuild() {
  auto& p = st_.p;
  const std::size_t n = p.size();
  ++st_.rebuilds;
  packed_ = false;  // wrapped and reordered below
  // The per-particle passes before the counting sort run on the threads (on two threads the
  // rebuild's serial parts were a few per cent of a run).
  run_equal_parts(n, kWorkParts, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      p.x[i] = wrap(p.x[i], length_m_);
      p.y[i] = wrap(p.y[i], width_m_);
    }
  });

  const double r_cell = st_.r_cell_m;
  auto is_big = [&](std::size_t i) { return p.radius[i] > r_cell; };
  const double cs = 2 * r_cell + st_.skin_m;
  const int nx = std::max(1, int(length_m_ / cs)), ny = std::max(1, int(width_m_ / cs));
  auto [zmin, zmax] = column_range(p.z);
  // A diverged state (NaN, or grains flung far away) must not size the grid: flag it for the
  // caller's guard and fall back to one layer of cells.
  const double extent = (zmax - zmin) / cs;
  bool cells_exact = true;  // every particle inside its cell's box (not in the fallback)
  if (!std::isfinite(extent) || extent > 1e5) {
    diverged_ = true;
    zmin = 0, zmax = 0;
    cells_exact = false;
  }
  const int nz = std::max(1, int((zmax - zmin) / cs) + 1);
  const double csx = length_m_ / nx, csy = width_m_ / ny;
  auto cell_of = [&](std::size_t i, int& cx, int& cy, int& cz) {
    const double fx = p.x[i] / csx, fy = p.y[i] / csy;
    cx = fx > 0 ? std::min(nx - 1, int(fx)) : 0;  // also maps NaN to a valid cell
    cy = fy > 0 ? std::min(ny - 1, int(fy)) : 0;
    const double fz = (p.z[i] - zmin) / cs;
    cz = fz > 0 && fz < nz ? int(fz) : (fz >= nz ? nz - 1 : 0);
  };
  const std::size_t ncell = std::size_t(nx) * ny * nz;
  std::vector<std::int32_t> cell_start(ncell + 1, 0), cell_items(n), cell_idx(n);
  run_equal_parts(n, kWorkParts, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      int cx, cy, cz;
      cell_of(i, cx, cy, cz);
      cell_idx[i] = std::int32_t((std::size_t(cz) * ny + cy) * nx + cx);
    }
  });
  std::int32_t most = 0;  // the most particles in one cell
  for (std::size_t i = 0; i < n; ++i) most = std::max(most, ++cell_start[cell_idx[i] + 1]);
  for (std::size_t c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
  {
    std::vector<std::int32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) cell_items[fill[cell_idx[i]]++] = std::int32_t(i);
  }
  // Reordering the particles by cell (cell_items is that order) puts the partners of a
  // particle next to it in memory: the pair loop then reads a few cache lines per particle
  // instead of one per partner, which keeps the cost per particle-step flat as cells grow.
  // perm[new] = old; the old list is translated through it below, history included.
  std::vector<std::int32_t> perm;
  if (reorder_ && n > 1) {
    perm = cell_items;
    permute(perm);
    std::vector<std::int32_t> idx(n);
    for (std::size_t k = 0; k < n; ++k) idx[k] = cell_idx[perm[k]];
    cell_idx.swap(idx);
    for (std::size_t k = 0; k < n; ++k) cell_items[k] = std::int32_t(k);
    if (!st_.mts_partner.empty()) {  // the partners' last averages follow them to new indices
      std::vector<std::int32_t> inv(n);
      for (std::size_t k = 0; k < n; ++k) inv[std::size_t(perm[k])] = std::int32_t(k);
      std::vector<std::pair<std::int32_t, std::size_t>> order;
      for (std::size_t q = 0; q < st_.mts_partner.size(); ++q)
        order.emplace_back(inv[std::size_t(st_.mts_partner[q])], q);
      std::sort(order.begin(), order.end());
      std::vector<double> f;
      for (std::size_t q = 0; q < order.size(); ++q) {
        st_.mts_partner[q] = order[q].first;
        f.insert(f.end(), st_.mts_force.begin() + std::ptrdiff_t(6 * order[q].second),
                 st_.mts_force.begin() + std::ptrdiff_t(6 * order[q].second + 6));
      }
      st_.mts_force.swap(f);
    }
  }
  find_fast();
  // Ownership rank: a sub-stepped particle owns all its pairs (its sub-steps then walk its own
  // row only), a big one all but those, an ordinary one those with higher-indexed ordinary
  // particles. Only an owner searches wide enough to find every partner.
  // Read once per candidate in the search, so kept as one byte per particle: the rank in the
  // low bits, and a wall flag (pairs of two wall particles are never listed).
  constexpr std::uint8_t kWallBit = 4;
  // Padded for scan_runs_8's eight-byte loads: every byte below n is written in the pass below.
  search_flags_.resize(n + 8);
  std::fill(search_flags_.begin() + std::ptrdiff_t(n), search_flags_.end(), std::uint8_t(0));
  st_.ref_x.resize(n), st_.ref_y.resize(n), st_.ref_z.resize(n);
  run_equal_parts(n, kWorkParts, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const int r = !fast_slot_.empty() && fast_slot_[i] >= 0 ? 2 : (is_big(i) ? 1 : 0);
      search_flags_[i] = std::uint8_t(r | (is_wall(p.role[i]) ? kWallBit : 0));
    }
    std::copy(p.x.begin() + b, p.x.begin() + e, st_.ref_x.begin() + b);
    std::copy(p.y.begin() + b, p.y.begin() + e, st_.ref_y.begin() + b);
    std::copy(p.z.begin() + b, p.z.begin() + e, st_.ref_z.begin() + b);
  });
  const std::uint8_t* flags = search_flags_.data();
  auto rank = [flags](std::size_t i) { return int(flags[i] & 3); };
  st_.drift_u_m.clear(), st_.drift_du_m.clear();  // nothing has drifted since this rebuild
  assign_layers();

  // The new list goes into the buffers of the one before the old (their capacity kept: no
  // allocation, and no page faults on fresh memory, at a rebuild of the same size).
  NeighborList old = std::move(st_.list);
  NeighborList& nl = st_.list;
  nl = std::move(spare_list_);
  nl.start.assign(n + 1, 0);
  const bool hist = law_.has_tangential();
  // The search runs over equal particle counts (its result, the list, is the same for any
  // split), taken by work stealing (run_ranges).
  const int nparts = threads_ == 1 ? 1 : 4 * threads_;
  auto& parts = search_parts_;  // kept between rebuilds: no regrowth of each part's list
  parts.resize(std::size_t(nparts));
  std::vector<double>& work = work_;  // per particle, for balance_ranges
  work.assign(n + 1, 0.0);

  // Offsets along one periodic axis covering +-reach cells, each distinct cell once.
  auto axis_offsets = [](int reach, int ncells, std::vector<int>& v) {
    v.clear();
    if (2 * reach + 1 >= ncells) {
      for (int k = 0; k < ncells; ++k) v.push_back(k);  // absolute cells
    } else {
      for (int k = -reach; k <= reach; ++k) v.push_back(k);
    }
  };
  // Appends j when within the cut-off. Branch-free: j is always written at out[m] and m moves
  // on only for a partner; about half the candidates are, so a branch here mispredicted at
  // random and was the search's largest cost. out is kept long enough by the caller.
  // Also counts the listed pairs that touch, for the ranges' balance (balance_ranges' work,
  // from the same distance: these positions are the rebuild's).
  auto consider = [&](std::int32_t* out, std::size_t& m, int& touching, const SearchSelf& self,
                      std::size_t j) {
    const Candidate c = test_candidate(self, p.x[j], p.y[j], p.z[j], p.radius[j], flags[j],
                                       st_.skin_m, length_m_, width_m_);
    out[m] = std::int32_t(j);
    m += std::size_t(c.listed);
    touching += int(c.touching);
  };
  // Just reordered, particle indices ascend with the cell index: an ordinary particle, which
  // owns only its pairs with higher indices, then skips every cell numbered below its own (half
  // of the 27), since all their particles have lower indices.
  const bool by_cell = !perm.empty();
  const double skin = st_.skin_m;
  // balance_ranges' work counts the touching pairs (on more than one thread). With histories
  // to move, those that have one (touching at their last evaluation, a step before these
  // positions) are counted in the transfer below instead: counting in the search was 6 of its
  // loop's 45 instructions a candidate, two threads' search 9 % slower than one thread's.
  const bool from_history = hist && !old.start.empty() && old.hx.size() == old.partner.size();
  const bool count = threads_ > 1 && !from_history;
#ifdef SEGSCALE_X86_MULTIVERSION
  // Eight candidates at a time where the distance test runs eight entries at a time.
  const bool wide_scan =
      std::min(distance_test_lanes.load(std::memory_order_relaxed), widest_distance_test()) == 8;
#endif
  std::vector<int> ox1, oy1;
  axis_offsets(1, nx, ox1), axis_offsets(1, ny, oy1);
  // Each thread lists the partners of its own range of i; the ranges are then concatenated in
  // order, so the list is the same whatever the thread count.
  run_equal_parts(n, nparts, [&](int t, std::size_t b, std::size_t e) {
    auto& out = parts[std::size_t(t)];
    std::size_t m = 0;          // entries so far; out itself is longer (see consider)
    std::vector<int> oxb, oyb;  // a big particle's wider offsets
    auto wrap_cell = [](int c, int nc) { return c < 0 ? c + nc : (c >= nc ? c - nc : c); };
    for (std::size_t i = b; i < e; ++i) {
      nl.start[i] = std::int32_t(m);
      int touching = 0;
      int cx, cy, cz;
      cell_of(i, cx, cy, cz);
      const int ri_rank = rank(i);
      const bool big = ri_rank > 0;  // searches a block sized for its reach
      const double reach_m = p.radius[i] + (ri_rank == 2 ? fast_reach_r_m_ : r_cell) + st_.skin_m;
      const int rx = big ? int(std::ceil(reach_m / csx)) : 1;
      const int ry = big ? int(std::ceil(reach_m / csy)) : 1;
      const int rz = big ? int(std::ceil(reach_m / cs)) : 1;
      const bool absx = 2 * rx + 1 >= nx, absy = 2 * ry + 1 >= ny;
      if (big) axis_offsets(rx, nx, oxb), axis_offsets(ry, ny, oyb);
      const auto& ox = big ? oxb : ox1;
      const auto& oy = big ? oyb : oy1;
      const std::size_t c0 = (std::size_t(cz) * ny + cy) * nx + cx;
      // An ordinary particle skips a neighbour cell that lies wholly beyond its reach from
      // where it sits in its own cell (13 % fewer instructions in the search, callgrind, paper
      // L2). g[0], g[2]: its distances to its cell's lower and upper faces per axis (g[1] = 0:
      // the same layer of cells); the reach is widened against rounding, so a pair at the
      // cut-off is never lost.
      const bool prune = !big && !absx && !absy && cells_exact;
      double gx[3] = {}, gy[3] = {}, gz[3] = {}, reach2 = 0;
      if (prune) {
        gx[0] = p.x[i] - cx * csx, gx[2] = (cx + 1) * csx - p.x[i];
        gy[0] = p.y[i] - cy * csy, gy[2] = (cy + 1) * csy - p.y[i];
        gz[0] = p.z[i] - (zmin + cz * cs), gz[2] = zmin + (cz + 1) * cs - p.z[i];
        reach2 = reach_m * reach_m * (1 + 1e-9);
      }
      // Reordered, an ordinary particle owns no pair in a lower layer of cells (z is not
      // periodic, so every such cell is numbered below its own), nor in the row below it in
      // its own layer unless that row wraps around: those rows are not visited at all.
      const bool half = by_cell && !big;
      const SearchSelf own{p.x[i], p.y[i], p.z[i], p.radius[i], std::uint8_t(flags[i] & kWallBit)};
      // Candidate runs [lo[q], hi[q]), q < nr, in order.
      auto scan_runs = [&](const std::int32_t* lo, const std::int32_t* hi, int nr) {
#ifdef SEGSCALE_X86_MULTIVERSION
        if (wide_scan) {
          if (count)
            return scan_runs_8<true>(lo, hi, nr, own, skin, length_m_, width_m_, p.x.data(),
                                     p.y.data(), p.z.data(), p.radius.data(), flags, out.data(), m);
          return scan_runs_8<false>(lo, hi, nr, own, skin, length_m_, width_m_, p.x.data(),
                                    p.y.data(), p.z.data(), p.radius.data(), flags, out.data(), m);
        }
#endif
        int touched = 0;
        for (int q = 0; q < nr; ++q) {
          touched +=
              count
                  ? scan_run<true>(lo[q], hi[q], own, skin, length_m_, width_m_, p.x.data(),
                                   p.y.data(), p.z.data(), p.radius.data(), flags, out.data(), m)
                  : scan_run<false>(lo[q], hi[q], own, skin, length_m_, width_m_, p.x.data(),
                                    p.y.data(), p.z.data(), p.radius.data(), flags, out.data(), m);
        }
        return touched;
      };
      auto scan_cells = [&](std::int32_t k0, std::int32_t k1) { return scan_runs(&k0, &k1, 1); };
      // An ordinary particle's runs of the reordered rows, gathered and then scanned in one
      // call (scan_runs), in the order the rows give them: at most 2 x 3 rows of two runs.
      // Every row of a particle takes the same path below, so no other entry comes between.
      std::array<std::int32_t, 16> run_lo, run_hi;
      int nruns = 0;
      // Room for every candidate of the reordered rows at once (at most 2 x 3 rows of 3
      // cells), instead of a check before each run.
      if (half && out.size() < m + 18 * std::size_t(most) + 8)
        out.resize(2 * (m + 18 * std::size_t(most) + 8));
      for (int dz = half ? 0 : -rz; dz <= rz; ++dz) {
        const int z = cz + dz;
        if (z < 0 || z >= nz) continue;
        const double g2z = prune ? gz[dz + 1] * gz[dz + 1] : 0;
        for (int oyv : oy) {
          if (half && dz == 0 && !absy && oyv < 0 && cy + oyv >= 0) continue;
          const int y = absy ? oyv : wrap_cell(cy + oyv, ny);
          const double g2yz = prune ? g2z + gy[oyv + 1] * gy[oyv + 1] : 0;
          if (by_cell && !big && !absx) {
            // Reordered (cell_items is the identity): the row's cells that x-1, x, x+1 keep
            // are runs of consecutive cells, and so of consecutive particles, each scanned as
            // one run (a row of three cells is one loop, not three: a cell holds about two
            // particles, and each loop's end was a mispredicted branch). Only the particles
            // after i in its own cell, and every particle of a higher-numbered cell, have
            // higher indices; the order of the entries is that of cell after cell.
            // A row wholly beyond reach (gx[1] = 0: its nearest cell is the one above or
            // below i's) is not visited.
            if (prune && g2yz > reach2) continue;
            const std::size_t row = (std::size_t(z) * ny + y) * nx;
            std::int32_t k0 = 0, k1 = 0;  // the run being gathered (none while k0 == k1)
            auto scan = [&] {             // out has room: see its resize before the layers' loop
              if (k0 == k1) return;
              if (nruns == int(run_lo.size()))
                touching += scan_runs(run_lo.data(), run_hi.data(), nruns), nruns = 0;
              run_lo[std::size_t(nruns)] = k0, run_hi[std::size_t(nruns)] = k1, ++nruns;
            };
            for (int oxv : ox) {
              const std::size_t c = row + std::size_t(wrap_cell(cx + oxv, nx));
              if (c < c0) continue;
              if (prune && g2yz + gx[oxv + 1] * gx[oxv + 1] > reach2) continue;
              const std::int32_t a = c == c0 ? std::int32_t(i) + 1 : cell_start[c];
              if (a != k1) {  // not the continuation of the run: a new one
                scan();
                k0 = a;
              }
              k1 = cell_start[c + 1];
            }
            scan();
            continue;
          }
          for (int oxv : ox) {
            const int x = absx ? oxv : wrap_cell(cx + oxv, nx);
            const std::size_t c = (std::size_t(z) * ny + y) * nx + x;
            if (by_cell && !big && c < c0) continue;
            if (prune && g2yz + gx[oxv + 1] * gx[oxv + 1] > reach2) continue;
            auto k0 = cell_start[c];
            const auto k1 = cell_start[c + 1];
            if (out.size() < m + std::size_t(k1 - k0) + 8)
              out.resize(2 * (m + std::size_t(k1 - k0) + 8));
            if (by_cell && !big) {
              // Reordered (cell_items is the identity): only the particles after i in its own
              // cell, and every particle of a higher-numbered cell, have higher indices.
              if (c == c0) k0 = std::int32_t(i) + 1;
              touching += scan_cells(k0, k1);
              continue;
            }
            for (std::int32_t k = k0; k < k1; ++k) {
              const std::size_t j = std::size_t(cell_items[k]);
              if (j == i) continue;
              // The pair belongs to the higher rank, and to the lower index within a rank.
              if (big) {
                const int rj = rank(j);
                if (rj > ri_rank || (rj == ri_rank && j < i)) continue;
              } else {
                if (j < i || rank(j) > 0) continue;
              }
              consider(out.data(), m, touching, own, j);
            }
          }
        }
      }
      if (nruns > 0) touching += scan_runs(run_lo.data(), run_hi.data(), nruns);  // gathered
      work[i + 1] = kWorkParticle + double(m - std::size_t(nl.start[i])) +
                    (kWorkContact - kWorkEntry) * touching;
    }
    out.resize(m);
  });
  std::size_t total = 0;
  std::vector<std::size_t> base(parts.size());
  for (std::size_t t = 0; t < parts.size(); ++t) base[t] = total, total += parts[t].size();
  nl.partner.resize(total);
  nl.start[n] = std::int32_t(total);
  // The pair loop's per-entry arrays (index_ranges' work, done here on the threads while the
  // list is in cache): each entry's row, and whether it has a history (below).
  owner_.resize(total), touched_.resize(total), row_lo_.resize(n), row_hi_.resize(n);
  if (hist) {
    nl.hx.resize(total), nl.hy.resize(total), nl.hz.resize(total);
  } else {
    nl.hx.clear(), nl.hy.clear(), nl.hz.clear();
  }
  run_equal_parts(n, nparts, [&](int t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) nl.start[i] += std::int32_t(base[t]);
    std::copy(parts[t].begin(), parts[t].end(), nl.partner.begin() + base[t]);
    fill_owners(b, e, std::int32_t(base[t] + parts[t].size()));
    // No pair has a history until the transfer below gives it its old one. Zeroed here, each
    // part its own entries (one serial pass over them took 76 us a rebuild on two threads,
    // paper L2: most of their lines were last written on the other core).
    const auto k0 = std::ptrdiff_t(base[t]), k1 = k0 + std::ptrdiff_t(parts[t].size());
    std::fill(touched_.begin() + k0, touched_.begin() + k1, 0);
    if (hist) {
      for (auto* h : {&nl.hx, &nl.hy, &nl.hz}) std::fill(h->begin() + k0, h->begin() + k1, 0.0);
    }
  });

  if (from_history) {
    // A new pair's history is zero; only the old entries that have one (the pairs that
    // touched at their last evaluation: about one entry in twenty) are looked up in the new
    // list, instead of every new entry being looked up in the old one (0.32 ms a rebuild on
    // one thread, paper L2). A reordered pair may have changed owner; its history is then
    // found under the other particle, with the sign flipped (the elastic displacement of i
    // relative to j is minus that of j relative to i). A zero history is +0 here, where
    // looking every entry up moved a flipped one as -0: no state hash changed (1, 2 and 3
    // threads, paper L2; L5; sub-stepped S1), and has_history is false for both.
    std::vector<std::int32_t>& inv = inv_perm_;  // new index of each old particle
    inv.resize(n);
    for (std::size_t k = 0; k < n; ++k)
      inv[perm.empty() ? k : std::size_t(perm[k])] = std::int32_t(k);
    auto find = [&](std::int32_t i, std::int32_t j) {  // the entry of j in i's new row, or -1
      for (auto e = nl.start[i]; e < nl.start[i + 1]; ++e) {
        if (nl.partner[e] == j) return e;
      }
      return std::int32_t(-1);
    };
    // Each pair is in one row of the old list and one of the new: the writes never meet.
    // Each old row's pairs with a history count as touching in the balance's work of its
    // particle (see count; a pair that changed owner counts for the other one: a work model).
    const bool count_work = threads_ > 1;
    run_equal_parts(n, nparts, [&](int, std::size_t ob, std::size_t oe) {
      for (std::size_t oi = ob; oi < oe; ++oi) {
        int touching = 0;
        for (auto o = old.start[oi]; o < old.start[oi + 1]; ++o) {
          if (!has_history(old, std::size_t(o))) continue;
          ++touching;
          const std::int32_t i = inv[oi], j = inv[std::size_t(old.partner[o])];
          double sgn = 1;
          std::int32_t e = find(i, j);
          if (e < 0) e = find(j, i), sgn = -1;
          if (e < 0) continue;  // parted beyond the cut-off: its history goes
          nl.hx[e] = sgn * old.hx[o], nl.hy[e] = sgn * old.hy[o], nl.hz[e] = sgn * old.hz[o];
          touched_[std::size_t(e)] = 1;
        }
        if (count_work) work[std::size_t(inv[oi]) + 1] += (kWorkContact - kWorkEntry) * touching;
      }
    });
  }
  spare_list_ = std::move(old);
  balance_ranges(true);
}

template <bool kTangential>
void System::compute_forces(PlaneForces* planes, double kick_h, bool drift_next) {
  auto& p = st_.p;
  auto& nl = st_.list;
  const int nt = threads_;
  const double kn = law_.kn_npm, gn = law_.gamma_n, dt = dt_s_;
  const bool pem = law_.per_effective_mass;
  const double L = length_m_, W = width_m_;
  const std::size_t np = planes ? planes->fz_n.size() : 0;
  for (auto& r : range_out_) r.max_overlap = 0;
  if (planes) {
    std::fill(planes->fx_n.begin(), planes->fx_n.end(), 0.0);
    std::fill(planes->fz_n.begin(), planes->fz_n.end(), 0.0);
  }

  // The packed positions follow every drift (drift_range, drift_lid); anything else that
  // moves particles (a rebuild's wrap and reordering, a restore) clears packed_. The
  // sub-stepped particles, moved by their own sub-steps, are never in the pair loop's entries,
  // but are repacked all the same (a few) so that the copy never goes stale.
  if (!packed_) pack_positions();
  for (const auto i : fast_) pack(std::size_t(i));
  // The pair loop reads the other ranges' particles from the packed copies (xyzr_, motion_)
  // alone, while their owners kick and drift them in the same job: on more than one thread the
  // drift packs into the other copy, which becomes the current one after the job.
  const double* xyzr = xyzr_[cur_];
  const double* mot = threads_ > 1 ? motion_[cur_] : nullptr;
  const int next = threads_ > 1 ? cur_ ^ 1 : cur_;
  auto& lid = st_.lid;
  const double plane_top = lid.ref_z_m + lid.plane_offset_m;
  const double drag = st_.drag_tau_s > 0 ? 1.0 / st_.drag_tau_s : 0.0;
  const BodyForces bf{gravity_,      drag,        kn,        gn,         pem,
                      bottom_plane_, lid.enabled, plane_top, lid.vz_mps, kick_h};
  // One job per range, with no hand-off inside: a range writes only its own particles. It
  // runs its own rows (the half list: a pair adds to both particles where both are its own)
  // and its ghosts (ghosts_: the other ranges' entries that reach its particles, which it
  // evaluates again for its side alone), then the body forces, the closing half kick and, with
  // drift_next, the next step's opening kick and drift. See ghosts_ for why the sums are those
  // of one thread.
  // Each range's time runs from the job's start on the calling thread, not from its own: a
  // worker starts about 0.4 us later (across the dies), and balanced on their own times the
  // calling thread waited that long for it at every step's end. Ranges run in turn (a test
  // team) time their own run.
  const auto job_t0 = std::chrono::steady_clock::now();
  const bool in_turn = team_->in_turn();
  for_ranges([&](int t, std::size_t b, std::size_t e) {
    const auto t0 = in_turn ? std::chrono::steady_clock::now() : job_t0;
    for (auto* v : {&p.fx, &p.fy, &p.fz, &p.tx, &p.ty, &p.tz})
      std::fill(v->begin() + b, v->begin() + e, 0.0);
    double *fx = p.fx.data(), *fy = p.fy.data(), *fz = p.fz.data();
    double *tx = p.tx.data(), *ty = p.ty.data(), *tz = p.tz.data();
    auto& plane_rec = range_out_[std::size_t(t)].plane_rec;
    plane_rec.clear();
    const std::size_t own = e - b;
    double mo = 0;
    // Four passes per batch of touching pairs: the distance test over the list entries
    // (find_touching, below), the gather of the touching pairs' other inputs, the contact law
    // (batch_contacts, vectorised), and the scatter (histories back, forces added in list order:
    // the sums, and so every result, are bit for bit those of a loop that does it all per pair).
    using F = ContactBatch;
    const ContactBatch a(batch_[t], batch_idx_[t]);
    // kGhost (a std::bool_constant): the batch holds ghosts, whose partner j alone is this
    // range's, and whose histories are the range's copies (h: the arrays a.k indexes).
    auto flush = [&](std::size_t n, double* hx, double* hy, double* hz, auto kGhost) {
      gather_motion<decltype(kGhost)::value>(a, n, p, mot, b, own);
      if constexpr (kTangential) {
        for (std::size_t q = 0; q < n; ++q) {
          const auto k = a.k[q];
          a[F::kHx][q] = hx[k], a[F::kHy][q] = hy[k], a[F::kHz][q] = hz[k];
        }
      }
      if (pem)
        batch_contacts<kTangential, true>(a.base, n, law_, dt);
      else
        batch_contacts<kTangential, false>(a.base, n, law_, dt);
      if constexpr (!kGhost) mo = overlap_record(a.base, n, mo);
      if constexpr (kTangential) {
        for (std::size_t q = 0; q < n; ++q) {
          const auto k = a.k[q];
          hx[k] = a[F::kHx][q], hy[k] = a[F::kHy][q], hz[k] = a[F::kHz][q];
        }
      }
      scatter_forces<kTangential, decltype(kGhost)::value>(a, n, b, own, fx, fy, fz, tx, ty, tz);
      // The stress profile's planes (sampled steps only), in the batch's order.
      for (std::size_t q = 0; q < n && np && !kGhost; ++q) {
        const auto i = std::size_t(a.i[q]), j = std::size_t(a.j[q]);
        const double zi = xyzr[4 * i + 2], zj = xyzr[4 * j + 2];
        const double fxi = a[F::kFx][q], fzi = a[F::kFz][q];
        if (t == nt - 1) {
          add_to_planes(*planes, planes->fx_n.data(), planes->fz_n.data(), zi, zj, fxi, fzi);
        } else {
          plane_rec.push_back({zi, zj, fxi, fzi});
        }
      }
    };
    // Entry by entry, not row by row: rows are a few entries long, and the end of each was a
    // mispredicted branch. Each run [k0, k1) goes backwards (see ghosts_).
    std::size_t n = 0;
    auto run = [&](std::int32_t k0, std::int32_t k1, const std::int32_t* owner,
                   const std::int32_t* partner, double* hx, double* hy, double* hz,
                   std::uint8_t* touched, auto kGhost) {
      for (auto k = k1; k > k0;) {
        k = find_touching<kTangential>(k0, k, owner, partner, xyzr, L, W, hx, hy, hz, touched,
                                       a.base, a.k, n);
        if (n == F::kSize) flush(n, hx, hy, hz, kGhost), n = 0;
      }
      flush(n, hx, hy, hz, kGhost), n = 0;
    };
    auto& g = ghosts_[std::size_t(t)];
    const auto ng = std::int32_t(g.owner.size());
    auto ghosts = [&](std::int32_t k0, std::int32_t k1) {
      if (k0 < k1)
        run(k0, k1, g.owner.data(), g.partner.data(), g.hx.data(), g.hy.data(), g.hz.data(),
            g.touched.data(), std::true_type{});
    };
    // The other ranges' particles this range reads (their exports), whose packed copies their
    // owners wrote at the end of the last job, on the other core: requested all at once here
    // rather than one miss at a time as the loop reaches them. Two threads +0.9 % (8/10).
    for (int u = 0; u < nt && mot; ++u) {
      if (u == t) continue;
      for (const std::int32_t i : export_idx_[std::size_t(u)])
        __builtin_prefetch(xyzr + 4 * std::size_t(i)), __builtin_prefetch(mot + 8 * std::size_t(i));
    }
    ghosts(g.below, ng);  // the higher ranges' (big particles' rows)
    const auto& runs = runs_[t];
    for (std::size_t r = runs.size(); r >= 2; r -= 2) {
      run(runs[r - 2], runs[r - 1], owner_.data(), nl.partner.data(), nl.hx.data(), nl.hy.data(),
          nl.hz.data(), touched_.data(), std::false_type{});
    }
    ghosts(0, g.below);  // the lower ranges'
    range_out_[std::size_t(t)].max_overlap = mo;
    for (const Spill& sp : fast_spill_) {  // the sub-stepped particles' pairs, over the step
      const std::size_t j = std::size_t(sp.j);
      if (j - b >= e - b) continue;
      p.fx[j] += sp.f[0], p.fy[j] += sp.f[1], p.fz[j] += sp.f[2];
      p.tx[j] += sp.f[3], p.ty[j] += sp.f[4], p.tz[j] += sp.f[5];
    }

    // Body forces, preparation drag and the flat backing planes (frictionless: they only
    // keep grains from slipping through the gaps of the wall-particle layers), and the lid's
    // force: its particles' contact forces and the grains' pushes on its plane, added in index
    // order.
    auto& lid_vals = range_out_[std::size_t(t)].lid_vals;
    lid_vals.clear();
    std::array<double, kBlock> lid_f;
    const auto& lid_idx = lid_idx_[t];
    std::size_t li = 0;
    auto body = [&](std::size_t c, std::size_t ce) {
      (drag > 0 ? body_forces_kick<true>
                : body_forces_kick<false>)(ce - c, bf, &free_[c], &p.mass[c], &p.radius[c],
                                           &p.inv_mass[c], &p.inv_inertia[c], &p.z[c], &p.vx[c],
                                           &p.vy[c], &p.vz[c], &p.wx[c], &p.wy[c], &p.wz[c],
                                           &p.fx[c], &p.fy[c], &p.fz[c], &p.tx[c], &p.ty[c],
                                           &p.tz[c], lid_f.data());
      for (; li < lid_idx.size() && std::size_t(lid_idx[li]) < ce; ++li)
        lid_f[std::size_t(lid_idx[li]) - c] = p.fz[std::size_t(lid_idx[li])];
      for (std::size_t i = 0; i < ce - c; ++i) {
        if (lid_f[i] != 0) lid_vals.push_back(lid_f[i]);  // a zero would not change the sum
      }
    };
    // With drift_next, the next step's kick and drift, in this job, each block's right after
    // its body forces and closing kick, while its particles are in L1: paper L2, one thread
    // +5 % (48 paired rounds, 37 won, AMD EPYC VM); two threads +2.0 % (20 paired rounds, 16
    // won; 48 rounds in all, 35 won) on the Intel Xeon VM with 2 MB of L2 a core, where on the
    // AMD one they had lost 1.5 % that way (0.993, 0.983, 0.980 in 12 rounds each), so the
    // eleventh round kept their passes apart.
    if (drift_next) {
      drift_range(t, b, e, next, body);
    } else {
      for (std::size_t c = b; c < e; c += kBlock) body(c, std::min(e, c + kBlock));
    }
    range_s_[std::size_t(t)].add(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  });
  for (int u = nt - 2; u >= 0 && np; --u) {  // in the pair loop's order (see ghosts_)
    for (const auto& c : range_out_[std::size_t(u)].plane_rec)
      add_to_planes(*planes, planes->fx_n.data(), planes->fz_n.data(), c[0], c[1], c[2], c[3]);
  }
  if (drift_next) cur_ = next;
  stats_.max_overlap_frac = 0;
  for (const auto& r : range_out_)
    stats_.max_overlap_frac = std::max(stats_.max_overlap_frac, r.max_overlap);
  lid.fz_n = 0;
  for (const auto& r : range_out_) {  // in range order: index order
    for (const double f : r.lid_vals) lid.fz_n += f;
  }
}

void System::pack_positions() {
  const auto& p = st_.p;
  const std::size_t n = p.size();
  // One copy of xyzr_ and none of motion_ on one thread (see xyzr_): zero-filled, unused ones
  // would be resident memory.
  const std::size_t copies = threads_ > 1 ? 2 : 1;
  // The second copy starts on a line too: n rounded up to a line's particles (two a line).
  const std::size_t stride = 4 * (n + n % 2);
  const std::size_t xyzr_size = stride * copies, motion_size = threads_ > 1 ? 16 * n : 0;
  if (xyzr_buf_.size() != xyzr_size || motion_buf_.size() != motion_size) {
    // On lines (LineVector), so that a particle's four values never straddle two cache lines
    // and no line holds two ranges' particles (see bounds_); motion_: one line a particle.
    xyzr_buf_.assign(xyzr_size, 0.0), motion_buf_.assign(motion_size, 0.0);
    xyzr_[0] = xyzr_buf_.data();
    xyzr_[1] = copies > 1 ? xyzr_[0] + stride : xyzr_[0];
    motion_[0] = motion_size ? motion_buf_.data() : nullptr;
    motion_[1] = motion_size ? motion_[0] + 8 * n : nullptr;
  }
  run_equal_parts(n, kWorkParts, [&](int, std::size_t b, std::size_t e) { pack(b, e, cur_); });
  packed_ = true;
}

void System::steps(long long n, PlaneForces* planes) {
  // Between two steps of one call the force pass's job also runs the next step's kick and
  // drift (drift_next): one job a step. A sub-stepped particle's sub-steps still run between
  // the drift and the force pass, with the others' largest speed from that drift (range_out_,
  // which the fused drift fills alike), so they give the bits of the passes apart
  // (Determinism.StepsInOneCallAreThoseOfOneCallEach).
  bool drifted = false;
  for (long long s = 0; s < n; ++s) {
    const bool last = s + 1 == n;
    drifted = advance(last ? planes : nullptr, drifted, !last);
  }
}

double System::lid_accel() const {
  const auto& lid = st_.lid;
  double a = (lid.fz_n - lid.load_n) / lid.mass_kg - gravity_;
  if (lid.drag_tau_s > 0) a -= lid.vz_mps / lid.drag_tau_s;
  return a;
}

void System::open_lid() {
  auto& lid = st_.lid;
  if (!lid.enabled) return;
  lid.vz_mps += 0.5 * dt_s_ * lid_accel();
  lid.ref_z_m += dt_s_ * lid.vz_mps;
}

void System::drift_range(int t, std::size_t b, std::size_t e, int buf) {
  drift_range(t, b, e, buf, [](std::size_t, std::size_t) {});
}

template <class B>
void System::drift_range(int t, std::size_t b, std::size_t e, int buf, B&& before) {
  auto& p = st_.p;
  const double h = 0.5 * dt_s_, dt = dt_s_;
  const double L = length_m_, W = width_m_;
  const std::int32_t* fslot = fast_.empty() ? nullptr : fast_slot_.data();
  const std::size_t nlay = layer_n_.size();
  const auto lid_layer = std::int32_t(nlay) - 1;  // measured in drift_lid()
  auto& sum = range_out_[std::size_t(t)].layer_sum;
  auto& dev = range_out_[std::size_t(t)].layer_dev;
  sum.assign(nlay, 0.0), dev.assign(nlay, 0.0);
  double v2max = 0;
  std::int32_t la = -1;  // the layer of the particles just passed, and its running values
  double lsum = 0, ldev = 0;
  std::int32_t lo = lid_layer, hi = -1;  // the layers this range's particles are in
  const auto& exp = export_idx_[std::size_t(t)];
  std::size_t xi = 0;
  // In blocks (kBlock) that stay in L1 between the vectorised kick and drift and the scalar
  // pass after.
  for (std::size_t c = b; c < e; c += kBlock) {
    const std::size_t ce = std::min(e, c + kBlock);
    before(c, ce);
    kick_drift(ce - c, h, dt, &free_[c], &p.inv_mass[c], &p.inv_inertia[c], &p.fx[c], &p.fy[c],
               &p.fz[c], &p.tx[c], &p.ty[c], &p.tz[c], &p.vx[c], &p.vy[c], &p.vz[c], &p.wx[c],
               &p.wy[c], &p.wz[c], &p.x[c], &p.y[c], &p.z[c]);
    if (packed_) {  // while the block is in L1
      pack_xyzr(c, ce, buf);
      for (; xi < exp.size() && std::size_t(exp[xi]) < ce; ++xi)
        pack_motion(std::size_t(exp[xi]), buf);
    }
    std::array<double, kBlock> ux, d2;
    displacements(ce - c, L, W, &p.x[c], &p.y[c], &p.z[c], &st_.ref_x[c], &st_.ref_y[c],
                  &st_.ref_z[c], &layer_[c], layer_pred_.data(), ux.data(), d2.data());
    if (fslot) {  // the partners' travel; a sub-stepped particle's own is in its sub-steps
      v2max =
          speed2_max(ce - c, &p.vx[c], &p.vy[c], &p.vz[c], &fslot[c], &layer_[c], lid_layer, v2max);
    }
    for (std::size_t i = c; i < ce; ++i) {
      // The layer's running sum and largest deviation stay in registers while the layer
      // does not change (particles ordered by cell come layer by layer), instead of a load
      // and a store through memory per particle; the sums add in the same order, so the
      // same bits.
      const auto a = layer_[i];
      if (a == lid_layer) continue;  // not moved yet
      if (a != la) {
        if (la >= 0) sum[std::size_t(la)] = lsum, dev[std::size_t(la)] = ldev;
        la = a, lsum = sum[std::size_t(a)], ldev = dev[std::size_t(a)];
        lo = std::min(lo, a), hi = std::max(hi, a);
      }
      lsum += ux[i - c];  // exact (on_grid)
      ldev = std::max(ldev, d2[i - c]);
    }
  }
  if (la >= 0) sum[std::size_t(la)] = lsum, dev[std::size_t(la)] = ldev;
  range_out_[std::size_t(t)].vmax2 = v2max;
  range_out_[std::size_t(t)].layer_span = {lo, hi};
  if (xi > 0) end_streams();
}

void System::pack_xyzr(std::size_t b, std::size_t e, int buf) {
  const auto& p = st_.p;
  pack_rows(e - b, &p.x[b], &p.y[b], &p.z[b], &p.radius[b], xyzr_[buf] + 4 * b);
}

void System::pack_motion(std::size_t i, int buf) {
  const auto& p = st_.p;
  double* m = motion_[buf] + 8 * i;  // a line of its own (pack_positions)
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_THREAD__)
  _mm_stream_pd(m, _mm_set_pd(p.vy[i], p.vx[i]));  // (high lane, low lane)
  _mm_stream_pd(m + 2, _mm_set_pd(p.wx[i], p.vz[i]));
  _mm_stream_pd(m + 4, _mm_set_pd(p.wz[i], p.wy[i]));
  _mm_stream_pd(m + 6, _mm_set_pd(p.inv_mass[i], p.radius[i]));
#else
  m[0] = p.vx[i], m[1] = p.vy[i], m[2] = p.vz[i], m[3] = p.wx[i], m[4] = p.wy[i];
  m[5] = p.wz[i], m[6] = p.radius[i], m[7] = p.inv_mass[i];
#endif
}

void System::end_streams() {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_THREAD__)
  _mm_sfence();
#endif
}

void System::drift_lid(int t) {
  const auto& idx = lid_idx_[std::size_t(t)];
  if (idx.empty()) return;
  auto& p = st_.p;
  const auto& lid = st_.lid;
  const double dt = dt_s_, L = length_m_, W = width_m_;
  const bool partners = !fast_.empty();       // the sub-steps need the others' largest speed
  const std::size_t a = layer_n_.size() - 1;  // the lid is the last group
  double lsum = 0, ldev = 0, v2max = range_out_[std::size_t(t)].vmax2;
  // A motion record only for the lid's particles that other ranges read (as drift_range).
  const auto& exp = export_idx_[std::size_t(t)];
  std::size_t xi = 0;
  // The lid's particles alone are in its group, so adding them here in index order gives the
  // sum drift_range would have given them (and max is order-free).
  for (const std::int32_t k : idx) {
    const auto i = std::size_t(k);
    if (lid.enabled) {
      p.vx[i] = lid.vx_mps, p.vy[i] = 0, p.vz[i] = lid.vz_mps;
      p.x[i] += dt * lid.vx_mps, p.z[i] += dt * lid.vz_mps;
      if (packed_) {
        pack_xyzr(i, i + 1, cur_);
        while (xi < exp.size() && exp[xi] < k) ++xi;
        if (xi < exp.size() && exp[xi] == k) pack_motion(i, cur_);
      }
    }
    if (partners && fast_slot_[i] < 0)
      v2max = std::max(v2max, p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]);
    const double u = min_image(p.x[i] - st_.ref_x[i], L);
    const double dx = u - layer_pred_[a];
    const double dy = min_image(p.y[i] - st_.ref_y[i], W);
    const double dz = p.z[i] - st_.ref_z[i];
    lsum += on_grid(u), ldev = std::max(ldev, dx * dx + dy * dy + dz * dz);
  }
  range_out_[std::size_t(t)].layer_sum[a] = lsum, range_out_[std::size_t(t)].layer_dev[a] = ldev;
  range_out_[std::size_t(t)].vmax2 = v2max;
  if (xi > 0) end_streams();
}

bool System::advance(PlaneForces* planes, bool drifted, bool drift_next) {
  auto& p = st_.p;
  auto& lid = st_.lid;
  const double h = 0.5 * dt_s_;
  const bool mts = !fast_.empty();
  if (!drifted) {
    open_lid();
    // Kick, drift, and the rebuild test's measurements of where each particle went (see
    // needs_rebuild), in one pass while the particle is in registers. Sub-stepped particles
    // move later, in advance_fast(), which needs the others' largest speed.
    for (auto& r : range_out_) r.vmax2 = 0;
    for_ranges([&](int t, std::size_t b, std::size_t e) {
      drift_range(t, b, e, cur_);
      drift_lid(t);
    });
  }
  if (mts) {
    double v2 = 0;
    for (const auto& r : range_out_) v2 = std::max(v2, r.vmax2);
    fast_vmax_ = std::sqrt(v2);
    fast_planes_target_ = planes;
    save_fast();
    advance_fast();
  }
  if (needs_rebuild()) {
    if (mts) {
      // The sub-steps ran on a list that may not have held throughout: take them back, rebuild
      // with the sub-stepped particles where they started, and run them again. The new list
      // holds while a sub-stepped particle's own motion plus its partners' (dt v_max, which
      // the partners make between the rebuild's positions and where the sub-steps see them)
      // stays inside the skin; beyond that a particle crossed a skin within one step, which
      // only a blow-up does.
      restore_fast();
      rebuild();
      advance_fast();
      if (fast_pairs_close(std::vector<double>(layer_n_.size(), 0.0))) diverged_ = true;
    } else {
      rebuild();
    }
  }
  // Forces, and the closing half kick of every free particle (its force is final once the
  // force pass has added its body forces; a sub-stepped particle's own sub-steps kicked it),
  // and with drift_next the next step's opening kick and drift.
  if (drift_next) {
    for (auto& r : range_out_) r.vmax2 = 0;
  }
  if (law_.has_tangential())
    compute_forces<true>(planes, h, drift_next);
  else
    compute_forces<false>(planes, h, drift_next);
  finish_fast(planes);
  if (lid.enabled) lid.vz_mps += h * lid_accel();
  ++st_.step;
  if (drift_next) {
    // The lid's particles move with the lid, whose force is known only now.
    open_lid();
    for (int t = 0; t < threads_; ++t) drift_lid(t);
  } else if (lid.enabled) {
    for (const auto& idx : lid_idx_) {
      for (const std::int32_t i : idx) p.vz[std::size_t(i)] = lid.vz_mps;
    }
  }
  return drift_next;
}

double System::kinetic_energy() const {
  const auto& p = st_.p;
  double e = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.inv_mass[i] == 0) continue;
    const double inertia = 1.0 / p.inv_inertia[i];
    e += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]) +
         0.5 * inertia * (p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i]);
  }
  return e;
}

double System::spring_energy() const {
  const auto& p = st_.p;
  const auto& nl = st_.list;
  double e = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (auto k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const std::size_t j = std::size_t(nl.partner[k]);
      const double dx = min_image(p.x[i] - p.x[j], length_m_);
      const double dy = min_image(p.y[i] - p.y[j], width_m_);
      const double dz = p.z[i] - p.z[j];
      const double ov = p.radius[i] + p.radius[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
      if (ov > 0) e += 0.5 * law_.kn_npm * ov * ov;
      if (!nl.hx.empty()) {
        e += 0.5 * law_.kt_npm * (nl.hx[k] * nl.hx[k] + nl.hy[k] * nl.hy[k] + nl.hz[k] * nl.hz[k]);
      }
    }
  }
  return e;
}

}  // namespace segscale::dem

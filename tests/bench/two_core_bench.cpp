// Whether two cores slow a streaming pass over each core's own data (not a test): the shape of
// the DEM step's body-force pass on two particle ranges, run three ways. Each range's pass
// reads 20 arrays and writes 10 a particle, then packs four of them into its rows (one of two
// copies, alternating, as System::xyzr_), after reading `--exported` of the other range's rows
// (the rows near the ranges' boundary that the other range's pair loop reads, about 330 in the
// paper's cell). The passes run (1) both ranges in turn on CPU 0, (2) range 0 on CPU 0 and
// range 1 on CPU 1, one after the other, and (3) the same at once, a join after each pass.
// On two vCPUs two dies apart, a pass over its own data alone ran faster on two cores than in
// turn (each range had an L2 to itself: 4.2 to 4.4 ns a particle against 4.9 to 5.1), while 330
// exchanged rows each way cost about 2.5 us a pass more (README "Performance");
// --stream-exports 1 writes the exported rows with non-temporal stores, past the writer's
// caches (three fifths of that back).
//
//   two_core_bench [--particles 3800] [--passes 5000] [--exported 330] [--stream-exports 0]

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "engine/core/line_aligned.h"
#include "tests/bench/bench_args.h"
#include "tests/bench/bench_cpu.h"
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace {

using segscale::bench::pin_to;

constexpr int kIn = 20, kOut = 10;
using Column = segscale::core::LineVector<double>;

struct Range {
  std::size_t n;
  std::vector<Column> in, out;
  Column rows[2];            // four doubles a particle, as System::xyzr_
  volatile double sink = 0;  // what the pass read of the other's rows (its thread's alone)
  explicit Range(std::size_t n_) : n(n_), in(kIn, Column(n_)), out(kOut, Column(n_, 0.0)) {
    for (int a = 0; a < kIn; ++a) {
      for (std::size_t i = 0; i < n; ++i)
        in[std::size_t(a)][i] = 1 + 1e-3 * double((7 * i + a) % 13);
    }
    for (auto& r : rows) r.assign(4 * n, 0.0);
  }
};

// The body pass's shape: 20 loads and 10 read-modify-writes a particle, vectorised (every
// array a __restrict parameter, as the DEM's passes take theirs).
[[gnu::noinline]] void stream_kernel(
    std::size_t n, const double* __restrict i0, const double* __restrict i1,
    const double* __restrict i2, const double* __restrict i3, const double* __restrict i4,
    const double* __restrict i5, const double* __restrict i6, const double* __restrict i7,
    const double* __restrict i8, const double* __restrict i9, const double* __restrict i10,
    const double* __restrict i11, const double* __restrict i12, const double* __restrict i13,
    const double* __restrict i14, const double* __restrict i15, const double* __restrict i16,
    const double* __restrict i17, const double* __restrict i18, const double* __restrict i19,
    double* __restrict o0, double* __restrict o1, double* __restrict o2, double* __restrict o3,
    double* __restrict o4, double* __restrict o5, double* __restrict o6, double* __restrict o7,
    double* __restrict o8, double* __restrict o9) {
  for (std::size_t k = 0; k < n; ++k) {
    const double s = i0[k] + i1[k] + i2[k] + i3[k] + i4[k] + i5[k] + i6[k] + i7[k] + i8[k] + i9[k] +
                     i10[k] + i11[k] + i12[k] + i13[k] + i14[k] + i15[k] + i16[k] + i17[k] +
                     i18[k] + i19[k];
    o0[k] = 0.5 * o0[k] + 0.001 * s;
    o1[k] = 0.5 * o1[k] + 0.002 * s;
    o2[k] = 0.5 * o2[k] + 0.003 * s;
    o3[k] = 0.5 * o3[k] + 0.004 * s;
    o4[k] = 0.5 * o4[k] + 0.005 * s;
    o5[k] = 0.5 * o5[k] + 0.006 * s;
    o6[k] = 0.5 * o6[k] + 0.007 * s;
    o7[k] = 0.5 * o7[k] + 0.008 * s;
    o8[k] = 0.5 * o8[k] + 0.009 * s;
    o9[k] = 0.5 * o9[k] + 0.01 * s;
  }
}
void stream(Range& r) {
  stream_kernel(r.n, r.in[0].data(), r.in[1].data(), r.in[2].data(), r.in[3].data(), r.in[4].data(),
                r.in[5].data(), r.in[6].data(), r.in[7].data(), r.in[8].data(), r.in[9].data(),
                r.in[10].data(), r.in[11].data(), r.in[12].data(), r.in[13].data(), r.in[14].data(),
                r.in[15].data(), r.in[16].data(), r.in[17].data(), r.in[18].data(), r.in[19].data(),
                r.out[0].data(), r.out[1].data(), r.out[2].data(), r.out[3].data(), r.out[4].data(),
                r.out[5].data(), r.out[6].data(), r.out[7].data(), r.out[8].data(),
                r.out[9].data());
}

// Rows [b, e) of four of the outputs into copy c; streamed: whole lines (two rows) with
// non-temporal stores where the CPU has them.
void pack(Range& r, int c, std::size_t b, std::size_t e, bool streamed) {
  const double *x = r.out[0].data(), *y = r.out[1].data(), *z = r.out[2].data(),
               *w = r.out[3].data();
  double* __restrict q = r.rows[c].data();
#if defined(__x86_64__) && defined(__GNUC__)
  if (streamed) {
    for (std::size_t k = b; k + 1 < e; k += 2) {
      _mm_stream_pd(q + 4 * k, _mm_set_pd(y[k], x[k]));
      _mm_stream_pd(q + 4 * k + 2, _mm_set_pd(w[k], z[k]));
      _mm_stream_pd(q + 4 * k + 4, _mm_set_pd(y[k + 1], x[k + 1]));
      _mm_stream_pd(q + 4 * k + 6, _mm_set_pd(w[k + 1], z[k + 1]));
    }
    _mm_sfence();
    return;
  }
#endif
  (void)streamed;
  for (std::size_t k = b; k < e; ++k) {
    q[4 * k] = x[k], q[4 * k + 1] = y[k], q[4 * k + 2] = z[k], q[4 * k + 3] = w[k];
  }
}

inline void relax() {
#if defined(__x86_64__) && defined(__GNUC__)
  _mm_pause();
#endif
}

struct Setup {
  std::size_t exported = 330;
  bool stream_exports = false;
};

// One range's pass at pass number it: the other's exported rows read from the current copy,
// its own stream, its rows packed into the next copy (range 0 exports its last rows, range 1
// its first, as the DEM's ranges meet at one boundary).
void pass(const Setup& s, Range& r, const Range& other, int it, bool low) {
  const std::size_t ex = std::min(s.exported, std::min(r.n, other.n)) / 2 * 2;
  if (ex > 0) {
    const double* q = other.rows[it & 1].data() + (low ? 0 : 4 * (other.n - ex));
    double acc = 0;
    for (std::size_t k = 0; k < 4 * ex; k += 8) acc += q[k];  // one load a line
    r.sink = acc;
  }
  stream(r);
  const int c = (it + 1) & 1;
  if (low) {
    pack(r, c, 0, r.n - ex, false);
    pack(r, c, r.n - ex, r.n, s.stream_exports);
  } else {
    pack(r, c, 0, ex, s.stream_exports);
    pack(r, c, ex, r.n, false);
  }
}

double ns_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
}

void report(const char* how, double a_ns, double b_ns, int passes, std::size_t n) {
  std::printf("%-34s range 0 %7.3f  range 1 %7.3f ns a particle a pass\n", how,
              a_ns / passes / double(n), b_ns / passes / double(n));
}

}  // namespace

int main(int argc, char** argv) {
  segscale::bench::Args args(
      "two_core_bench",
      "usage: two_core_bench [--particles 3800] [--passes 5000] [--exported 330] "
      "[--stream-exports 0]\n",
      {"--particles", "--passes", "--exported", "--stream-exports"});
  int code = 0;
  if (!args.parse(argc, argv, code)) return code;
  std::size_t n = 3800;
  int passes = 5000, streamed = 0;
  Setup s;
  if (!args.number("--particles", n, std::size_t(64), std::size_t(1) << 24) ||
      !args.number("--passes", passes, 1, 1000000) ||
      !args.number("--exported", s.exported, std::size_t(0), std::size_t(1) << 24) ||
      !args.number("--stream-exports", streamed, 0, 1))
    return 2;
  s.stream_exports = streamed != 0;
  if (std::thread::hardware_concurrency() < 2) {
    std::printf("# not run: needs 2 CPUs\n");
    return 0;
  }
  Range a(n), b(n);
  for (int w = 0; w < 200; ++w) pass(s, a, b, w, true), pass(s, b, a, w, false);
  std::printf("# %zu particles a range, %zu exported rows each way, %s stores for them\n", n,
              std::min(s.exported, n) / 2 * 2, s.stream_exports ? "non-temporal" : "plain");
  pin_to(0);
  {
    double ta = 0, tb = 0;
    for (int it = 0; it < passes; ++it) {
      auto t0 = std::chrono::steady_clock::now();
      pass(s, a, b, it, true);
      ta += ns_since(t0);
      t0 = std::chrono::steady_clock::now();
      pass(s, b, a, it, false);
      tb += ns_since(t0);
    }
    report("in turn on CPU 0:", ta, tb, passes, n);
  }
  for (const bool together : {false, true}) {
    // started: the passes range 1 may begin; done1: those it finished. Range 1 begins pass it
    // after range 0's (one after the other) or with it (together), and range 0 waits for range
    // 1's before its next.
    std::atomic<int> started{0}, done1{0};
    double ta = 0, tb = 0;
    std::thread worker([&] {
      pin_to(1);
      for (int it = 0; it < passes; ++it) {
        while (started.load(std::memory_order_acquire) <= it) relax();
        const auto t0 = std::chrono::steady_clock::now();
        pass(s, b, a, it, false);
        tb += ns_since(t0);
        done1.store(it + 1, std::memory_order_release);
      }
    });
    for (int it = 0; it < passes; ++it) {
      if (together) started.store(it + 1, std::memory_order_release);
      const auto t0 = std::chrono::steady_clock::now();
      pass(s, a, b, it, true);
      ta += ns_since(t0);
      if (!together) started.store(it + 1, std::memory_order_release);
      while (done1.load(std::memory_order_acquire) <= it) relax();
    }
    worker.join();
    report(together ? "CPUs 0 and 1 together:" : "CPUs 0 and 1, one after the other:", ta, tb,
           passes, n);
  }
  return 0;
}

// The DEM integrator against closed forms: two-sphere collisions (restitution and duration,
// both damping conventions), energy conservation without dissipation, an oblique impact in
// the sliding and the sticking regime, periodic images. Each test starts from a few particles
// in a large box, as HOOMD's pair tests do.
#include "engine/dem/system.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "engine/dem/contact/linear_oscillator.h"
#include "engine/dem/geometry.h"

namespace segscale::dem {
namespace {

constexpr double kRho = 2500;
constexpr double kBox = 0.05;  // large periodic box: no image ever interacts

ContactLaw law(double gamma, bool pem, double mu = 0) {
  ContactLaw l;
  l.kn_npm = 8.1e5;
  l.kt_npm = 8.1e5;
  l.gamma_n = l.gamma_t = gamma;
  l.per_effective_mass = pem;
  l.friction = mu;
  return l;
}

// A granular gas for the determinism tests: n grains of radius 0.6 mm at random in a 12 mm
// periodic box, between heights of 1 and 11 mm (they fall onto the bottom plane).
constexpr double kGasBox = 0.012;
Particles gas(std::uint64_t seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Particles p;
  for (int i = 0; i < n; ++i)
    p.add(u(rng) * kGasBox, u(rng) * kGasBox, 0.001 + u(rng) * 0.01, 6e-4, kRho, Role::kBulk, 0);
  return p;
}

struct Collision {
  double restitution, duration_s;
};

// Two equal spheres approaching head on along x at relative speed v; the contact lasts from the
// first step with overlap to the first step without, interpolated linearly within the step.
Collision collide(const ContactLaw& l, double d, double v, double dt) {
  Particles p;
  const double r = d / 2;
  p.add(0.02, 0.025, 0.025, r, kRho, Role::kBulk, 0);
  p.add(0.02 + d + 2 * v * dt, 0.025, 0.025, r, kRho, Role::kBulk, 0);
  p.vx[0] = v / 2, p.vx[1] = -v / 2;
  System s(p, kBox, kBox, l, dt, 0, false);
  s.initialise();
  auto gap = [&] { return s.particles().x[1] - s.particles().x[0] - d; };
  double t_in = -1, t_out = -1, g_prev = gap(), t = 0;
  for (int k = 0; k < 1000000 && t_out < 0; ++k) {
    s.step();
    t += dt;
    const double g = gap();
    if (t_in < 0 && g < 0) t_in = t - dt * g / (g - g_prev);
    if (t_in >= 0 && g >= 0) t_out = t - dt * g / (g - g_prev);
    g_prev = g;
  }
  const auto& q = s.particles();
  return {(q.vx[1] - q.vx[0]) / v, t_out - t_in};
}

TEST(TwoSphereCollision, MatchesAnalyticForBothDampingConventions) {
  const double d = 1.5e-3;
  const double m = kRho * std::numbers::pi / 6 * d * d * d, m_eff = m / 2;
  struct Case {
    double gamma;
    bool pem;
  };
  // per_effective_mass 12 1/s (nearly elastic), and absolute damping giving zeta 0.05 and 0.6.
  const double c05 = 0.05 * 2 * std::sqrt(8.1e5 * m_eff), c60 = 0.6 * 2 * std::sqrt(8.1e5 * m_eff);
  for (const Case c : {Case{12, true}, Case{c05, false}, Case{c60, false}, Case{0, false}}) {
    const Oscillator o{m_eff, 8.1e5, c.pem ? c.gamma * m_eff : c.gamma};
    const auto exact = clamped_collision(o);
    const double dt = collision_time_s(o) / 400;
    const auto sim = collide(law(c.gamma, c.pem), d, 0.5, dt);
    // Velocity Verlet is second order, but the force switches on and off inside a step; with
    // 400 steps per collision both errors are below 1e-3 (relative) and 2 steps (duration).
    EXPECT_NEAR(sim.restitution, exact.restitution, 1e-3) << "gamma " << c.gamma;
    EXPECT_NEAR(sim.duration_s, exact.overlap_duration_s, 2 * dt) << "gamma " << c.gamma;
  }
}

TEST(TwoSphereCollision, AcrossThePeriodicBoundaryIsTheSame) {
  const double d = 1.5e-3, dt = 2e-8;
  Particles p;
  p.add(kBox - 0.0004, 0.025, 0.025, d / 2, kRho, Role::kBulk, 0);
  p.add(kBox - 0.0004 + d + 1e-6, 0.025, 0.025, d / 2, kRho, Role::kBulk, 0);  // wraps
  p.vx[0] = 0.25, p.vx[1] = -0.25;
  System s(p, kBox, kBox, law(0, false), dt, 0, false);
  s.initialise();
  for (int k = 0; k < 2000; ++k) s.step();
  // Elastic: the spheres swap velocities (equal masses), whichever image they met through.
  EXPECT_NEAR(s.particles().vx[0], -0.25, 1e-3);
  EXPECT_NEAR(s.particles().vx[1], 0.25, 1e-3);
}

TEST(Geometry, MinimumImageAndWrap) {
  EXPECT_DOUBLE_EQ(min_image(0.9, 1.0), -0.1 + 0.0 * 1);
  EXPECT_DOUBLE_EQ(min_image(-0.7, 1.0), 0.30000000000000004);
  EXPECT_DOUBLE_EQ(min_image(0.3, 1.0), 0.3);
  EXPECT_DOUBLE_EQ(wrap(1.25, 1.0), 0.25);
  EXPECT_DOUBLE_EQ(wrap(-0.25, 1.0), 0.75);
  EXPECT_GE(wrap(-1e-18, 1.0), 0.0);
  EXPECT_LT(wrap(-1e-18, 1.0), 1.0);
}

TEST(Geometry, SlabVolumesOfASphereSumToItsVolume) {
  const double r = 0.75e-3, zc = 3.3e-3;
  double sum = 0;
  for (int k = 0; k < 12; ++k) sum += sphere_slab_volume(zc, r, k * 0.4e-3, (k + 1) * 0.4e-3);
  // Exact in real arithmetic; rounding of the cubic primitives leaves ~1e-15 relative.
  EXPECT_NEAR(sum, 4.0 / 3.0 * std::numbers::pi * r * r * r, 1e-14 * r * r * r);
  EXPECT_NEAR(sphere_slab_volume(0, r, 0, 1), 2.0 / 3.0 * std::numbers::pi * r * r * r, 1e-20);
}

// A random gas of 200 touching-prone spheres in a periodic box without damping or friction:
// kinetic plus spring energy is a conserved quantity of the exact dynamics; the leapfrog keeps
// it to O((omega dt)^2) without drift.
double energy_error(double dt_scale) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const double L = 0.012, d = 1.5e-3;
  Particles p;
  for (int i = 0; i < 200; ++i) {
    p.add(u(rng) * L, u(rng) * L, 0.002 + u(rng) * 0.008, d / 2 * (0.8 + 0.4 * u(rng)), kRho,
          Role::kBulk, 0);
  }
  for (std::size_t i = 0; i < p.size(); ++i)
    p.vx[i] = u(rng) - 0.5, p.vy[i] = u(rng) - 0.5, p.vz[i] = u(rng) - 0.5;
  // Start from non-overlapping positions by shrinking until no pair overlaps is unnecessary:
  // overlaps at t = 0 only add spring energy, which is part of the conserved total.
  const double m_eff = kRho * std::numbers::pi / 6 * std::pow(0.8 * d, 3) / 2;
  const double dt = dt_scale * collision_time_s({m_eff, 8.1e5, 0}) / 50;
  Particles q = p;
  for (std::size_t i = 0; i < q.size(); ++i) q.z[i] = 0.002 + (q.z[i] - 0.002);
  System s(q, L, L, law(0, false), dt, 0, false);
  s.initialise();
  const double e0 = s.kinetic_energy() + s.spring_energy();
  double worst = 0;
  const int steps = int(4000 / dt_scale);
  for (int k = 0; k < steps; ++k) {
    s.step();
    // The box is open in z (no planes, no gravity): grains leaving in z simply fly away.
    worst = std::max(worst, std::abs(s.kinetic_energy() + s.spring_energy() - e0) / e0);
  }
  return worst;
}

TEST(EnergyConservation, LeapfrogErrorIsSecondOrderAndBounded) {
  const double e1 = energy_error(1.0), e2 = energy_error(0.5);
  EXPECT_LT(e1, 5e-3);  // 50 steps per collision of the lightest pair
  // Halving dt should divide the error by about 4; 2.5 allows for the contact on/off events.
  EXPECT_GT(e1 / e2, 2.5) << e1 << " " << e2;
}

// A sphere hits a frozen wall particle (infinite mass) head on at normal speed vn, spinning so
// that its contact point slides at vt (v_x - r w_y = vt with v_x = 0: the centre does not
// travel sideways, so the contact normal stays vertical); springs undamped.
struct Oblique {
  double dvx, wy, normal_rebound;
};
Oblique oblique(double mu, double vt, double vn, double dt) {
  const double d = 1.5e-3, r = d / 2;
  Particles p;
  p.add(0.025, 0.025, 0.010, r, kRho, Role::kBottomWall, 0);
  p.add(0.025, 0.025, 0.010 + d + vn * dt, r, kRho, Role::kBulk, 0);
  p.vz[1] = -vn;
  p.wy[1] = -vt / r;
  System s(p, kBox, kBox, law(0, false, mu), dt, 0, false);
  s.initialise();
  for (int k = 0; k < 200000; ++k) {
    s.step();
    if (s.particles().z[1] - s.particles().z[0] > d + 10 * vn * dt && s.particles().vz[1] > 0)
      break;
  }
  return {s.particles().vx[1], s.particles().wy[1], s.particles().vz[1] / vn};
}

TEST(ObliqueImpact, SlidingThroughoutTakesMuTimesTheNormalImpulse) {
  const double vn = 0.2, vt = 1.0, mu = 0.1;  // vt > 7/2 mu (1+e) vn: slides the whole time
  const double m = kRho * std::numbers::pi / 6 * std::pow(1.5e-3, 3);
  const double dt = collision_time_s({m, 8.1e5, 0}) / 500;
  const auto o = oblique(mu, vt, vn, dt);
  const double r = 0.75e-3, inertia = 0.4 * m * r * r;
  // 500 steps per collision: the leapfrog's on/off error is below 1e-3 of each impulse.
  EXPECT_NEAR(o.normal_rebound, 1.0, 1e-3);
  // Tangential impulse J = -mu (1 + e) m vn against the sliding direction; at the contact
  // point below the centre it turns the spin by -r J / I.
  EXPECT_NEAR(o.dvx, -mu * 2 * vn, 1e-3 * mu * 2 * vn);
  const double w0 = -vt / r;
  EXPECT_NEAR(o.wy - w0, -m * o.dvx * r / inertia, 1e-3 * std::abs(m * o.dvx * r / inertia));
}

TEST(ObliqueImpact, StickingFollowsTheTangentialOscillator) {
  // With friction that never saturates, the contact point's tangential speed oscillates with
  // omega_t = sqrt(kt / (2/7 m)) during the normal contact time pi/omega_n, so it leaves with
  // vt cos(pi omega_t / omega_n) = vt cos(pi sqrt(7/2)) for kt = kn.
  const double vn = 0.2, vt = 0.05;
  const double m = kRho * std::numbers::pi / 6 * std::pow(1.5e-3, 3);
  const double dt = collision_time_s({m, 8.1e5, 0}) / 1000;
  const auto o = oblique(1e6, vt, vn, dt);
  const double r = 0.75e-3;
  const double vc_out = o.dvx - r * o.wy;  // contact point below the sphere: v_x - r w_y
  // The closed form assumes a fixed contact normal; the centre drifts sideways by ~0.1 um
  // during the contact, tilting the normal by ~1e-4 rad under a normal impulse four times the
  // tangential one, which moves the result by ~2e-3. The leapfrog's own error is ~1e-5.
  EXPECT_NEAR(vc_out / vt, std::cos(std::numbers::pi * std::sqrt(3.5)), 3e-3);
  // Angular momentum about the contact point, I w_y + m r v_x, is conserved up to that tilt.
  const double inertia = 0.4 * m * r * r;
  EXPECT_NEAR(m * r * o.dvx + inertia * o.wy, inertia * (-vt / r), 2e-3 * inertia * vt / r);
}

TEST(History, NoTangentialHistoryWithoutFriction) {
  Particles p;
  p.add(0.01, 0.01, 0.01, 7.5e-4, kRho, Role::kBulk, 0);
  p.add(0.0114, 0.01, 0.01, 7.5e-4, kRho, Role::kBulk, 0);
  System s(p, kBox, kBox, law(12, true, 0.0), 1e-7, 0, false);
  s.initialise();
  EXPECT_EQ(s.neighbors().partner.size(), 1u);
  EXPECT_TRUE(s.neighbors().hx.empty());
  System f(p, kBox, kBox, law(12, true, 0.5), 1e-7, 0, false);
  f.initialise();
  EXPECT_EQ(f.neighbors().hx.size(), 1u);
}

// A pair's tangential history lives while it touches and is cleared the step it parts. The
// pair loop clears only the pairs that touched at their last evaluation; that record is
// derived again from the histories when a snapshot is restored, which the restored run's very
// first step (the one in which the pair parts) relies on. At a later contact the spring must
// start from zero, not from the last contact's stretch.
TEST(History, ClearedWhenThePairParts) {
  const double d = 1.5e-3, vn = 0.2, vt = 0.05, dt = 1e-7;  // about 50 steps of contact
  Particles p;
  p.add(0.02, 0.025, 0.025, d / 2, kRho, Role::kBulk, 0);
  p.add(0.02 + d + 10 * vn * dt, 0.025, 0.025, d / 2, kRho, Role::kBulk, 0);
  p.vx[1] = -vn, p.vy[1] = vt;
  auto make = [&] {
    auto s = std::make_unique<System>(p, kBox, kBox, law(12, true, 0.5), dt, 0, false);
    s->set_skin(1e-3);  // the parted pair stays listed
    s->initialise();
    return s;
  };
  auto history = [](const System& s) {
    const auto& nl = s.neighbors();
    return std::array<double, 3>{nl.hx.at(0), nl.hy.at(0), nl.hz.at(0)};
  };
  auto gap = [d](const System& s) {
    const auto& q = s.particles();
    return std::hypot(q.x[1] - q.x[0], q.y[1] - q.y[0], q.z[1] - q.z[0]) - d;
  };
  const std::array<double, 3> none{0, 0, 0};
  auto s = make();
  ASSERT_EQ(s->neighbors().partner.size(), 1u);
  for (int k = 0; k < 1000 && gap(*s) >= 0; ++k) s->step();
  ASSERT_LT(gap(*s), 0);
  SystemState last;  // the last state in contact
  for (int k = 0; k < 1000 && gap(*s) < 0; ++k) {
    EXPECT_NE(history(*s), none) << "step " << k << " of the contact";
    last = s->snapshot();
    s->step();
  }
  ASSERT_GT(gap(*s), 0);
  ASSERT_EQ(s->neighbors().partner.size(), 1u);
  EXPECT_EQ(history(*s), none);
  auto r = make();
  r->restore(last);
  r->step();
  ASSERT_GT(gap(*r), 0);
  EXPECT_EQ(history(*r), none);
}

// Heights after 3000 steps of a granular gas with friction on `threads` threads. in_turn: one
// thread runs the threads' shares one after another (see System::set_threads).
std::vector<double> gas_heights(const Particles& p, int threads, bool in_turn = false) {
  System s(p, kGasBox, kGasBox, law(12, true, 0.5), 1e-7, 9.81, true);
  s.set_threads(threads, in_turn);
  s.initialise();
  for (int k = 0; k < 3000; ++k) s.step();
  const auto& z = s.particles().z;
  return {z.begin(), z.end()};
}

TEST(Determinism, AnyThreadCountGivesTheBitsOfOne) {
  // in_turn: one thread runs the ranges one after another, with timings (and so splits: see
  // System::balance_ranges) unlike those of threads side by side.
  const Particles p = gas(9, 300);
  auto run = [&](int threads, bool in_turn = false) { return gas_heights(p, threads, in_turn); };
  // Every sum is added in the order one thread adds it, whatever the split into ranges and
  // whichever thread ran which range. A granular gas amplifies a rounding difference
  // chaotically (a range's ghosts added before its own rows' terms made a different
  // trajectory within these 3000 steps: checked), so equal bits are the check.
  const auto one = run(1);
  EXPECT_EQ(one, run(1));
  EXPECT_EQ(one, run(2));
  EXPECT_EQ(one, run(2, true));
  EXPECT_EQ(one, run(3));
  EXPECT_EQ(one, run(3, true));
  // Ranges of about 40 particles, thinner than the rows' reach: a range's ghosts then come
  // from rows two and more ranges below it.
  EXPECT_EQ(one, run(8, true));
}

// A big particle (larger than the cells are sized for) owns its pairs with lower indices too,
// so its row reaches particles in lower ranges, which evaluate those entries as ghosts before
// their own rows (the one-thread order: the list runs backwards). The gas above has none; here
// six spheres 2.5 times the others' radius. Those ghosts run after the own rows fails this
// test (checked).
TEST(Determinism, BigParticlesAnyThreadCountGivesTheBitsOfOne) {
  Particles p = gas(13, 300);
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 6; ++k)
    p.add(u(rng) * kGasBox, u(rng) * kGasBox, 0.002 + u(rng) * 0.008, 1.5e-3, kRho, Role::kBulk, 1);
  const auto one = gas_heights(p, 1);
  EXPECT_EQ(one, gas_heights(p, 2));
  EXPECT_EQ(one, gas_heights(p, 3));
}

// The eight- and four-wide distance tests (AVX-512, AVX2) against the scalar one, in a gas
// that makes and breaks contacts (histories set and cleared) and rebuilds: the same bits, as
// each lane does the scalar loop's arithmetic and the touching lanes keep its order. On a CPU
// without them the widths asked for fall back to the widest there is, and the test compares
// that against itself.
TEST(Determinism, WideDistanceTestsGiveTheBitsOfTheScalarOne) {
  Particles p = gas(11, 400);
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 400; ++i) p.vx[i] = u(rng), p.vy[i] = u(rng);
  auto run = [&](int lanes) {
    const int used = set_distance_test_lanes(lanes);
    EXPECT_LE(used, lanes);
    System s(p, kGasBox, kGasBox, law(12, true, 0.5), 1e-7, 9.81, true);
    s.set_reorder(true);
    s.initialise();
    s.steps(3000);
    set_distance_test_lanes(8);
    EXPECT_GT(s.rebuilds(), 2);
    return std::array{s.particles().x, s.particles().z, s.particles().vx, s.particles().wy};
  };
  const int widest = set_distance_test_lanes(8);
  const auto eight = run(8), four = run(4), scalar = run(1);
  EXPECT_EQ(eight, scalar) << widest << " lanes against scalar";
  EXPECT_EQ(four, scalar) << std::min(widest, 4) << " lanes against scalar";
  EXPECT_NE(eight[1], p.z) << "nothing moved";
}

// restore() into a system that has moved on since the snapshot: what the step derives from the
// state and keeps between steps (the pair loop's packed positions, the ranges, the rebuild
// test's layers) must follow the restored state, not the one the system had. The continued
// run, a fresh system restored from the snapshot and the moved-on one restored from it all
// give the same bits, on one thread and on two.
TEST(Restore, IntoASystemThatHasMovedOnGivesTheSameBits) {
  const Particles p = gas(4, 300);
  for (const int threads : {1, 2}) {
    auto make = [&] {
      auto s = std::make_unique<System>(p, kGasBox, kGasBox, law(12, true, 0.5), 1e-7, 9.81, true);
      s->set_threads(threads);
      s->set_reorder(true);
      s->initialise();
      return s;
    };
    auto a = make();
    a->steps(500);
    const SystemState snap = a->snapshot();
    a->steps(1500);  // on past the snapshot, through rebuilds (so reorderings) of its own
    const long long moved_rebuilds = a->rebuilds();
    auto b = make();
    b->restore(snap);
    b->steps(1500);
    a->restore(snap);
    a->steps(1500);
    auto c = make();
    c->steps(500);
    c->steps(1500);  // the run that never stopped
    EXPECT_GT(moved_rebuilds, snap.rebuilds) << "threads " << threads;
    EXPECT_EQ(a->particles().z, c->particles().z) << "threads " << threads;
    EXPECT_EQ(b->particles().z, c->particles().z) << "threads " << threads;
    EXPECT_EQ(a->particles().vx, c->particles().vx) << "threads " << threads;
  }
}

// More ranges than particles: two spheres on 3 threads are 3 ranges, on 8 (run in turn) 8, most
// of them empty (no particles, no layers for the rebuild test to combine, no entries, no
// ghosts). Each sphere's
// force comes from its one contact, so there is no sum whose order could differ: every thread
// count gives the bits of one thread, through a collision and the rebuilds around it.
TEST(Determinism, MoreRangesThanParticlesGiveTheBitsOfOneThread) {
  auto run = [](int threads, bool in_turn = false) {
    const double d = 1.5e-3, v = 0.5, dt = 1e-7;
    Particles p;
    p.add(0.02, 0.025, 0.025, d / 2, kRho, Role::kBulk, 0);
    p.add(0.02 + 1.2 * d, 0.025, 0.025 + 0.3 * d, d / 2, kRho, Role::kBulk, 0);
    p.vx[0] = v / 2, p.vx[1] = -v / 2;
    System s(p, kBox, kBox, law(12, true, 0.5), dt, 0, false);
    s.set_reorder(true);
    s.set_skin(1e-4);
    s.set_threads(threads, in_turn);
    s.initialise();
    for (int k = 0; k < 20000; ++k) s.step();
    EXPECT_GT(s.rebuilds(), 3) << threads << " threads";  // the rebuild test ran and fired
    const auto& q = s.particles();
    return std::vector<double>{q.x[0], q.x[1], q.z[0], q.z[1], q.vx[0], q.vx[1], q.wy[0], q.wy[1]};
  };
  const auto one = run(1);
  // They collided and parted: the sphere behind in x, which came forward, now moves back.
  EXPECT_LT(one[0] < one[1] ? one[4] : one[5], 0);
  EXPECT_EQ(run(2), one);
  EXPECT_EQ(run(3), one);
  EXPECT_EQ(run(8, true), one);
}

// The rebuild test's layer sums are exact only below 2^21 m (on_grid), and then the same for
// any split. A cell so wide that one layer's drifts could sum past that: 300 spheres of 100 m
// radius, 2 km apart in one layer of a 40 km cell, all moving at 2.5e4 m/s (25 m a step, each
// within 1e-6 of that), so nothing touches and nothing strays from its layer by more than
// centimetres against a skin of 200 m: no other reason for a rebuild. In 700 steps the drifts
// reach 17.5 km and the layer's sum 5e6 m, where the sums over one range and over two part in
// their last bits (without the guard this fails, with one rebuild); a rebuild whenever the
// sum could reach 2^20 m (which sets every drift to 0) keeps them exact, so every thread count
// gives the same state.
TEST(Determinism, LayerSumsStayExactInACellWideEnoughToLeaveTheirRange) {
  auto run = [](int threads) {
    const double L = 4e4, r = 100;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    Particles p;
    for (int k = 0; k < 300; ++k) {
      p.add(1000 + 2000 * (k % 20), 1000 + 2000 * (k / 20), r, r, kRho, Role::kBulk, 0);
      p.vx[std::size_t(k)] = 2.5e4 * (1 + 1e-6 * u(rng));
    }
    System s(p, L, L, law(0, false), 1e-3, 0, false);
    s.set_skin(200);
    s.set_threads(threads, true);
    s.initialise();
    for (int k = 0; k < 700; ++k) s.step();
    EXPECT_GE(s.rebuilds(), 5) << threads << " threads";  // about every 140 steps, at 3.5 km
    EXPECT_FALSE(s.diverged());
    return s.snapshot().drift_u_m;
  };
  const auto one = run(1);
  EXPECT_EQ(run(2), one);
  EXPECT_EQ(run(3), one);
}

// System::steps fuses the closing kick of one step with the opening kick and drift of the
// next (one pass and one hand-off between threads a step less); it must give the bits of
// the same steps one call each. A sheared bed between a wall-particle floor and a moving,
// pressure-driven lid (whose particles move only once every range's force on the lid is
// summed), with friction, reordering rebuilds and 1 and 2 threads; chunks of 1 to 50 steps,
// as a shear cell calls it between its samples. Also with a light intruder on 4 sub-steps,
// whose sub-steps run between the fused drift and the force pass. And every thread count the
// bits of one: with 8 ranges in turn, the lid's particles make a range of their own whose
// rows reach into the one below (its motion records are read there: System::drift_lid).
TEST(Determinism, StepsInOneCallAreThoseOfOneCallEach) {
  auto run = [](int threads, bool chunked, int substeps, bool in_turn = false) {
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> u(0, 1);
    const double L = 0.012, r = 6e-4, wr = 5e-4, top = 0.009;
    Particles p;
    for (int ix = 0; ix < 12; ++ix) {
      for (int iy = 0; iy < 12; ++iy) {
        const double x = (ix + 0.5) * L / 12, y = (iy + 0.5) * L / 12;
        p.add(x, y, wr, wr, kRho, Role::kBottomWall, 0);
        p.add(x, y, top, wr, kRho, Role::kTopWall, 0);
      }
    }
    for (int i = 0; i < 300; ++i)
      p.add(u(rng) * L, u(rng) * L, 0.002 + u(rng) * 0.005, r, kRho, Role::kBulk, 0);
    if (substeps > 1) p.add(L / 2, L / 2, 0.0045, r / 2, kRho, Role::kIntruder, 0);
    System s(p, L, L, law(12, true, 0.5), 1e-7, 9.81, true);
    s.set_intruder_substeps(substeps);
    Lid lid;
    lid.enabled = true;
    lid.mass_kg = 2e-3;
    lid.load_n = 0.05;
    lid.vx_mps = 0.2;
    lid.ref_z_m = top;
    lid.plane_offset_m = -wr;
    s.set_lid(lid);
    s.set_reorder(true);
    s.set_threads(threads, in_turn);
    s.initialise();
    const int total = 3000;
    for (int k = 0, m = 1; k < total; k += m, m = m % 50 + 7) {
      m = std::min(m, total - k);
      if (chunked) {
        s.steps(m);
      } else {
        for (int q = 0; q < m; ++q) s.step();
      }
    }
    EXPECT_EQ(s.steps(), total);
    EXPECT_GT(s.rebuilds(), 2);  // else the reordering was not exercised
    auto q = s.particles();
    std::vector<double> all(q.x.begin(), q.x.end());
    for (const auto* v : {&q.y, &q.z, &q.vx, &q.vz, &q.wy})
      all.insert(all.end(), v->begin(), v->end());
    all.push_back(s.lid().vz_mps), all.push_back(s.lid().ref_z_m);
    all.push_back(s.lid().fz_n);
    return all;
  };
  for (const int substeps : {1, 4}) {
    std::vector<double> one;  // one thread, chunked
    for (const int threads : {1, 2}) {
      const auto chunked = run(threads, true, substeps);
      if (threads == 1) one = chunked;
      EXPECT_EQ(chunked, run(threads, false, substeps))
          << threads << " threads, " << substeps << " sub-steps";
      EXPECT_EQ(chunked, one) << threads << " threads, " << substeps << " sub-steps";
    }
    EXPECT_EQ(run(8, true, substeps, true), one)
        << "8 ranges in turn, " << substeps << " sub-steps";
  }
}

// The neighbour search right after a rebuild against all pairs: every pair closer than the
// sum of its radii plus the skin is listed exactly once (never a pair of two wall particles),
// and no other. Grains of 1.2 and 1.5 mm with a 4 mm sphere and a layer of wall particles, in a
// box of 6 x 5 cells, reordered by cell and not; this is what the search's shortcuts (the half
// stencil, its own cell started after i, cells beyond the reach skipped) must never change.
// Reordered, the search takes its candidates eight at a time on AVX-512 CPUs: the list it
// gives is also compared, entry for entry, with the one-at-a-time scan's.
TEST(NeighborSearch, ListsEveryPairWithinTheCutOffOnce) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const double L = 0.0125, W = 0.011;
  Particles p;
  for (int k = 0; k < 30; ++k)
    p.add(u(rng) * L, u(rng) * W, 0.0, 7.5e-4, kRho, Role::kBottomWall, 0);
  p.add(0.5 * L, 0.5 * W, 0.006, 2e-3, kRho, Role::kBulk, 1);
  for (int k = 0; k < 700; ++k) {
    p.add(u(rng) * L, u(rng) * W, 0.0008 + 0.012 * u(rng), k % 2 ? 6e-4 : 7.5e-4, kRho, Role::kBulk,
          0);
  }
  for (const bool reorder : {false, true}) {
    System s(p, L, W, law(12, true, 0.5), 1e-7, 0, false);
    s.set_reorder(reorder);
    s.set_skin(3e-4);
    s.initialise();
    const auto& q = s.particles();
    const auto& nl = s.neighbors();
    const std::size_t n = q.size();
    std::vector<int> listed(n * n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      for (auto k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        const auto j = std::size_t(nl.partner[k]);
        ++listed[std::min(i, j) * n + std::max(i, j)];
      }
    }
    int within = 0;
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        const double dx = min_image(q.x[i] - q.x[j], L), dy = min_image(q.y[i] - q.y[j], W);
        const double dz = q.z[i] - q.z[j], cut = q.radius[i] + q.radius[j] + 3e-4;
        const bool walls = is_wall(q.role[i]) && is_wall(q.role[j]);
        const int expect = !walls && dx * dx + dy * dy + dz * dz < cut * cut ? 1 : 0;
        within += expect;
        ASSERT_EQ(listed[i * n + j], expect)
            << "pair " << i << "-" << j << " at " << std::sqrt(dx * dx + dy * dy + dz * dz)
            << " m, cut-off " << cut << " m, reorder " << reorder;
      }
    }
    EXPECT_GT(within, 2000);
    if (reorder) {
      const int widest = set_distance_test_lanes(1);
      System one(p, L, W, law(12, true, 0.5), 1e-7, 0, false);
      one.set_reorder(true);
      one.set_skin(3e-4);
      one.initialise();
      set_distance_test_lanes(8);
      EXPECT_EQ(one.neighbors().start, nl.start) << widest << " lanes against one";
      EXPECT_EQ(one.neighbors().partner, nl.partner) << widest << " lanes against one";
    }
  }
}

// The pair loop gathers touching pairs into batches of 128 for its vectorised contact law and
// scatters the forces back, each range into its own particles (the others' pairs with them as
// ghosts: System::ghosts_). Against the superposition of each touching pair evaluated alone (a
// two-particle System, so no batch ever holds more than one pair): a 5 mm sphere with 300
// touching 0.6 mm grains (its row spans two batches and part of a third) among 400 random
// grains, random velocities and spins, for both damping rules, with and without friction, on 1
// and 3 threads. Only the order of the sums differs, so the forces agree to 1e-12 of the
// largest.
TEST(PairLoop, BatchedForcesAreTheSumOfEveryPairAlone) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-1, 1);
  const double box = 0.03, rb = 5e-3, rs = 6e-4, c = 0.015;
  Particles p;
  p.add(c, c, c, rb, kRho, Role::kBulk, 1);
  for (int k = 0; k < 300; ++k) {  // on the big sphere, overlapping it by 5 % of a diameter
    const double zc = u(rng), phi = std::numbers::pi * u(rng), s = std::sqrt(1 - zc * zc);
    const double d = rb + rs - 0.06e-3;
    p.add(c + d * s * std::cos(phi), c + d * s * std::sin(phi), c + d * zc, rs, kRho, Role::kBulk,
          0);
  }
  for (int k = 0; k < 400; ++k) {
    p.add(c + 0.014 * u(rng), c + 0.014 * u(rng), c + 0.014 * u(rng), rs, kRho, Role::kBulk, 0);
  }
  for (auto* v : {&p.vx, &p.vy, &p.vz}) {
    for (double& x : *v) x = 0.3 * u(rng);
  }
  for (auto* v : {&p.wx, &p.wy, &p.wz}) {
    for (double& x : *v) x = 300 * u(rng);
  }
  const std::size_t n = p.size();
  for (const ContactLaw& l : {law(12, true, 0.5), law(12, false, 0.5), law(12, true, 0.0)}) {
    std::vector<std::array<double, 6>> ref(n, std::array<double, 6>{});
    int big_pairs = 0;
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
        const double rr = p.radius[i] + p.radius[j];
        if (dx * dx + dy * dy + dz * dz >= rr * rr) continue;
        big_pairs += i == 0;
        Particles two;
        for (std::size_t q : {i, j}) {
          two.add(p.x[q], p.y[q], p.z[q], p.radius[q], kRho, Role::kBulk, 0);
          two.vx.back() = p.vx[q], two.vy.back() = p.vy[q], two.vz.back() = p.vz[q];
          two.wx.back() = p.wx[q], two.wy.back() = p.wy[q], two.wz.back() = p.wz[q];
        }
        System s(two, box, box, l, 1e-7, 0, false);
        s.initialise();
        const auto& q = s.particles();
        for (int a = 0; a < 2; ++a) {
          const std::size_t t = a ? j : i;
          const double f[6] = {q.fx[a], q.fy[a], q.fz[a], q.tx[a], q.ty[a], q.tz[a]};
          for (int m = 0; m < 6; ++m) ref[t][m] += f[m];
        }
      }
    }
    ASSERT_GT(big_pairs, 2 * 128);  // the big sphere's row needs more than two batches
    double fmax = 0, tmax = 0;
    for (const auto& f : ref) {
      for (int m = 0; m < 3; ++m) fmax = std::max(fmax, std::abs(f[m]));
      for (int m = 3; m < 6; ++m) tmax = std::max(tmax, std::abs(f[m]));
    }
    ASSERT_GT(fmax, 0);
    if (l.has_tangential()) {
      ASSERT_GT(tmax, 0);
    }
    for (int threads : {1, 3}) {
      System s(p, box, box, l, 1e-7, 0, false);
      s.set_threads(threads);
      s.initialise();
      const auto& q = s.particles();
      for (std::size_t i = 0; i < n; ++i) {
        const double f[6] = {q.fx[i], q.fy[i], q.fz[i], q.tx[i], q.ty[i], q.tz[i]};
        for (int m = 0; m < 6; ++m) {
          ASSERT_NEAR(f[m], ref[i][m], 1e-12 * (m < 3 ? fmax : std::max(tmax, 1e-300)))
              << "particle " << i << " component " << m << " threads " << threads << " friction "
              << l.friction << " per_effective_mass " << l.per_effective_mass;
        }
      }
    }
  }
}

// The blow-up guard's figure, the step's largest overlap as a fraction of its pair's smaller
// diameter, is exact: the pair loop divides only where a vectorised test by multiplication says
// a batch could hold a new largest, and that test must never skip one. 300 grains spread
// evenly over a big sphere (a Fibonacci lattice, turned by each seed; they do not touch each
// other), all overlapping it by the same 0.05 mm but for rounding (their fractions differ in
// the 14th digit), so which one is largest, and in which of the row's three batches, is down
// to the last bits; compared bit for bit with every touching pair's own quotient (the same
// expression), on 1 and 3 threads. A test with a slack of 1e-9 instead of -1e-12 fails here.
TEST(PairLoop, LargestOverlapFractionIsExactToTheLastBit) {
  const double box = 0.03, rb = 8e-3, rs = 6e-4, c = 0.015;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 2 * std::numbers::pi);
    const double turn = u(rng);
    Particles p;
    p.add(c, c, c, rb, kRho, Role::kBulk, 1);
    for (int k = 0; k < 300; ++k) {
      const double zc = 1 - 2 * (k + 0.5) / 300, sz = std::sqrt(1 - zc * zc);
      const double phi = turn + k * std::numbers::pi * (3 - std::sqrt(5.0));
      const double d = rb + rs - 0.05e-3;
      p.add(c + d * sz * std::cos(phi), c + d * sz * std::sin(phi), c + d * zc, rs, kRho,
            Role::kBulk, 0);
    }
    double expected = 0, least = 1;
    int touching = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
        const double ri = p.radius[i], rj = p.radius[j];
        const double r2 = dx * dx + dy * dy + dz * dz;
        if (r2 >= (ri + rj) * (ri + rj)) continue;
        ++touching;
        const double f = (ri + rj - std::sqrt(r2)) / (2 * std::min(ri, rj));
        expected = std::max(expected, f), least = std::min(least, f);
      }
    }
    ASSERT_GE(touching, 300);                       // more than two batches of 128
    ASSERT_LT(expected - least, 1e-12 * expected);  // a near tie
    ASSERT_GT(expected, least);
    for (int threads : {1, 3}) {
      System s(p, box, box, law(12, true, 0.5), 1e-7, 0, false);
      s.set_threads(threads);
      s.initialise();
      EXPECT_EQ(s.last_force_stats().max_overlap_frac, expected)
          << "seed " << seed << ", threads " << threads;
    }
  }
}

}  // namespace
}  // namespace segscale::dem

namespace segscale::dem {
namespace {

// Multiple time stepping. A light intruder (0.75 mm) meets a bulk grain (1.5 mm, 8x heavier)
// head on, springs undamped, at the paper's dt = 1e-6 s: the collision lasts t_c = 2.45 steps,
// which a single-rate run samples too coarsely (e = 1.23 for the exact 1). With the intruder and
// its contact on 4 sub-steps, the grain still moving on the coarse step (it gets the intruder's
// force averaged over each step and extrapolated to the step's end), e is within 3 % of 1, and
// closer than single rate at the dt the stability check would pick for the pair (6.9e-7 s:
// e = 1.11). The momentum the pair leaves with is the momentum it came with: the grain's
// impulse is the intruder's, exactly (rounding only).
struct SmallHit {
  double restitution, momentum_error;
};
SmallHit small_hit(int substeps, double dt) {
  const double di = 0.75e-3, dj = 1.5e-3, v = 0.5;
  Particles p;
  p.add(0.02, 0.025, 0.025, di / 2, kRho, Role::kIntruder, 0);
  p.add(0.02 + (di + dj) / 2 + v * dt, 0.025, 0.025, dj / 2, kRho, Role::kBulk, 0);
  p.vx[0] = v;
  System s(p, kBox, kBox, law(0, false), dt, 0, false);
  s.set_intruder_substeps(substeps);
  s.initialise();
  const double p0 = p.mass[0] * v;
  for (int k = 0; k < int(2e-4 / dt); ++k) s.step();  // long apart again
  const auto& q = s.particles();
  EXPECT_GT(q.x[1] - q.x[0], (di + dj) / 2);
  return {(q.vx[1] - q.vx[0]) / v, (q.mass[0] * q.vx[0] + q.mass[1] * q.vx[1] - p0) / p0};
}

TEST(MultipleTimeStepping, LightIntruderCollisionIsElasticAndKeepsMomentum) {
  const auto coarse = small_hit(1, 1e-6), mts = small_hit(4, 1e-6);
  const auto auto_dt = small_hit(1, 6.9e-7), fine = small_hit(1, 1.25e-7);
  EXPECT_NEAR(fine.restitution, 1.0, 5e-3);  // 20 steps per collision: the reference
  EXPECT_NEAR(mts.restitution, 1.0, 3e-2);
  EXPECT_LT(std::abs(mts.restitution - 1), std::abs(auto_dt.restitution - 1));
  EXPECT_LT(std::abs(mts.restitution - 1), std::abs(coarse.restitution - 1));
  EXPECT_LT(std::abs(mts.momentum_error), 1e-12);
  // Converges with the coarse step: at dt = 2.5e-7 s (8 sub-steps) within 0.5 %.
  EXPECT_NEAR(small_hit(8, 2.5e-7).restitution, 1.0, 5e-3);
}

// The same light intruder hitting a frozen wall particle with spin, friction never saturating:
// its tangential oscillator has omega_t dt = 2.3 at dt = 1e-6 s, past the explicit limit of 2,
// so one step per dt is unstable; on 16 sub-steps it follows the closed form of the sticking
// impact (see StickingFollowsTheTangentialOscillator) as a fine single-rate run does.
TEST(MultipleTimeStepping, StickingImpactBeyondTheSingleRateLimit) {
  const double d = 0.75e-3, r = d / 2, vn = 0.2, vt = 0.05, dt = 1e-6;
  auto run = [&](int substeps) {
    Particles p;
    p.add(0.025, 0.025, 0.010, 0.75e-3, kRho, Role::kBottomWall, 0);
    p.add(0.025, 0.025, 0.010 + 0.75e-3 + r + vn * dt, r, kRho, Role::kIntruder, 0);
    p.vz[1] = -vn;
    p.wy[1] = -vt / r;
    ContactLaw l = law(0, false, 1e6);
    System s(p, kBox, kBox, l, dt, 0, false);
    s.set_intruder_substeps(substeps);
    s.initialise();
    for (int k = 0; k < 400; ++k) s.step();
    const auto& q = s.particles();
    return std::pair{(q.vx[1] - r * q.wy[1]) / vt, q.vz[1] / vn};
  };
  const auto [vc_single, vn_single] = run(1);
  const auto [vc, rebound] = run(16);
  // Tolerances as in the single-rate sticking test (3e-3 from the normal's tilt); the
  // rebound is elastic to 1e-2 with 16 sub-steps of a 4-step-long collision.
  EXPECT_NEAR(vc, std::cos(std::numbers::pi * std::sqrt(3.5)), 5e-3);
  EXPECT_NEAR(rebound, 1.0, 1e-2);
  // One step per dt does not integrate it: far off, or blown up.
  EXPECT_FALSE(std::abs(vc_single - vc) < 0.05 && std::abs(vn_single - 1.0) < 0.05)
      << vc_single << " " << vn_single;
}

}  // namespace
}  // namespace segscale::dem

namespace segscale::dem {
namespace {

// The list check of a sub-stepped particle: a 0.75 mm intruder bounces between two frozen
// 1.5 mm grains 2 mm apart. At 60 m/s it closes 80 % of the skin (75 um) per step: after every
// step every touching pair is in the list, and the elastic bounces keep the speed. At 100 m/s
// it would cross more than a skin within one step, which no list rebuilt between steps can
// follow: the system says so (diverged(), which a shear cell's guard turns into a failed run)
// instead of computing with a list that misses a contact.
struct Bounce {
  std::string missed;
  bool diverged;
  double speed;
  long long contacts, rebuilds;
};
Bounce bounce(double v) {
  const double di = 0.75e-3, db = 1.5e-3, dt = 1e-6;
  Particles p;
  p.add(0.020, 0.025, 0.025, db / 2, kRho, Role::kBottomWall, 0);
  p.add(0.020 + (di + db) + 2e-3, 0.025, 0.025, db / 2, kRho, Role::kBottomWall, 0);
  p.add(0.020 + (di + db) / 2 + 1e-3, 0.025, 0.025, di / 2, kRho, Role::kIntruder, 0);
  p.vx[2] = v;
  System s(p, kBox, kBox, law(0, false), dt, 0, false);
  s.set_intruder_substeps(8);
  s.initialise();
  Bounce out{"", false, 0, 0, 0};
  for (int step = 0; step < 1000 && !s.diverged(); ++step) {  // dozens of bounces
    s.step();
    const auto& q = s.particles();
    const auto& nl = s.neighbors();
    std::size_t i = 0;  // the intruder's index (rebuilds reorder)
    while (q.role[i] != Role::kIntruder) ++i;
    out.speed = std::abs(q.vx[i]);
    for (std::size_t j = 0; j < q.size(); ++j) {
      if (j == i || std::abs(q.x[i] - q.x[j]) >= q.radius[i] + q.radius[j]) continue;
      ++out.contacts;
      bool listed = false;
      for (auto k = nl.start[i]; k < nl.start[i + 1] && !listed; ++k)
        listed = std::size_t(nl.partner[k]) == j;
      if (!listed && out.missed.empty()) out.missed = "step " + std::to_string(step);
    }
  }
  out.diverged = s.diverged();
  out.rebuilds = s.rebuilds();
  return out;
}

// The drift's largest partner speed, vectorised (an integer max of the values' bit patterns),
// against one particle at a time with std::max, bit for bit: speeds from 0 through subnormal
// to infinite, NaNs, sub-stepped particles and the lid's layer left out, every length from 0
// to 40 (the vector loops' tails) and a start value above and below the particles'.
TEST(MultipleTimeStepping, PartnerSpeedMaxIsThatOfOneParticleAtATime) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3, 3);
  std::uniform_int_distribution<int> pick(0, 15);
  const double special[] = {0.0,
                            -0.0,
                            4.9e-324,
                            1e-160,
                            std::numeric_limits<double>::infinity(),
                            std::numeric_limits<double>::quiet_NaN(),
                            1e160};
  const std::int32_t lid = 5;
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = std::size_t(trial % 41);
    std::vector<double> vx(n), vy(n), vz(n);
    std::vector<std::int32_t> fslot(n), layer(n);
    for (std::size_t i = 0; i < n; ++i) {
      const int k = pick(rng);
      vx[i] = k < 7 ? special[k] : u(rng), vy[i] = u(rng), vz[i] = k == 8 ? -0.0 : u(rng);
      if (k == 9) vy[i] = 0, vz[i] = 0;
      fslot[i] = pick(rng) == 0 ? 3 : -1;
      layer[i] = pick(rng) == 0 ? lid : pick(rng) % 5;
    }
    const double m0 = trial % 3 == 0 ? 50.0 : 0.0;
    double expected = m0;
    for (std::size_t i = 0; i < n; ++i) {
      if (fslot[i] >= 0 || layer[i] == lid) continue;
      expected = std::max(expected, vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]);
    }
    const double got =
        speed2_max(n, vx.data(), vy.data(), vz.data(), fslot.data(), layer.data(), lid, m0);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(got), std::bit_cast<std::uint64_t>(expected))
        << "trial " << trial << ": " << got << " against " << expected;
  }
}

TEST(MultipleTimeStepping, FastIntruderNeverOutrunsTheList) {
  const auto ok = bounce(60);
  EXPECT_EQ(ok.missed, "");
  EXPECT_FALSE(ok.diverged);
  EXPECT_GT(ok.contacts, 20);
  EXPECT_GT(ok.rebuilds, 100);  // the list had to follow it
  EXPECT_NEAR(ok.speed, 60, 0.6);
  EXPECT_TRUE(bounce(100).diverged);
}

// The flat backing planes. A grain resting on the bottom plane under gravity settles where the
// spring carries its weight, kn delta = m g: leapfrog's fixed point is that exactly, and the
// dashpot (per effective mass, about ten decay times over the run) leaves 5e-5 of the start's
// offset, so 1e-3 of delta (1.3e-10 m) is tolerance for rounding and that residue alone.
TEST(BackingPlanes, GrainSettlesOnTheBottomPlaneUnderItsWeight) {
  const double r = 1e-3, g = 9.81;
  Particles p;
  p.add(0.01, 0.01, r, r, kRho, Role::kBulk, 0);
  const double m = p.mass[0];
  ContactLaw l = law(1e5, true);
  System s(p, 0.02, 0.02, l, 1e-7, g, true);
  s.initialise();
  for (int k = 0; k < 2000; ++k) s.step();
  const double delta = m * g / l.kn_npm;
  EXPECT_NEAR(s.particles().z[0], r - delta, 1e-3 * delta);
  EXPECT_NEAR(s.particles().vz[0], 0, 1e-3 * delta / 2e-5);  // delta over a decay time
}

// The lid's force is its wall particles' contact forces plus every grain's push on its backing
// plane. A grain touching both the lid's plane and one lid particle, undamped and frictionless,
// with a lid too heavy to move within a step: after one step the lid feels kn times each
// overlap (the pair's along its normal's z), recomputed here from the state the step left.
// Both are about 1e-2 N; 1e-9 relative is rounding.
TEST(BackingPlanes, LidFeelsItsParticlesAndItsPlane) {
  const double r = 1e-3, rw = 5e-4;
  Particles p;
  p.add(0.01, 0.01, 0.01, r, kRho, Role::kBulk, 0);
  const double reach = r + rw - 2e-6;  // the pair overlaps by 2e-6 m, 1e-4 m off the vertical
  p.add(0.0101, 0.01, 0.01 + std::sqrt(reach * reach - 1e-8), rw, kRho, Role::kTopWall, 0);
  System s(p, 0.02, 0.02, law(0, false), 1e-7, 0, false);
  Lid lid;
  lid.enabled = true;
  lid.mass_kg = 1e6;
  lid.ref_z_m = p.z[1];
  lid.plane_offset_m = r - 3e-6 - (lid.ref_z_m - p.z[0]);  // the grain overlaps it by 3e-6 m
  s.set_lid(lid);
  s.initialise();
  s.step();
  const auto& q = s.particles();
  std::size_t i = q.role[0] == Role::kBulk ? 0 : 1, w = 1 - i;  // rebuilds may reorder
  const double kn = law(0, false).kn_npm;
  const double plane = kn * (q.z[i] + r - (s.lid().ref_z_m + s.lid().plane_offset_m));
  const double dx = q.x[w] - q.x[i], dz = q.z[w] - q.z[i];
  const double d = std::hypot(dx, dz);
  const double pair = kn * (r + rw - d) * dz / d;
  ASSERT_GT(plane, 0);
  ASSERT_GT(pair, 0);
  EXPECT_NEAR(s.lid().fz_n, plane + pair, 1e-9 * (plane + pair));
  EXPECT_NEAR(q.fz[i], -(plane + pair), 1e-9 * (plane + pair));
}

}  // namespace
}  // namespace segscale::dem

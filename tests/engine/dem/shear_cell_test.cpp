// The shear cell as a whole: static force balance of a settled column, walls that no grain
// crosses, bit-for-bit snapshot/restore and seeds, guards that stop a blow-up with a reason,
// and a scene paying only for what it needs.
#include "engine/dem/shear_cell.h"

#include "engine/dem/geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "tests/support/small_cell.h"

namespace segscale::dem {
namespace {

using segscale::testing::small_cell;

TEST(ShearCell, SettledColumnCarriesWeightPlusLoadAcrossEveryPlane) {
  auto s = small_cell("L2");
  s.u0_mps = 0;  // no shear: a column at rest under the lid
  s.settle_s = 0.3;
  s.duration_s = 0.05;
  s.sample_every_s = 0.0005;
  ShearCell cell(s, 1);
  ASSERT_TRUE(cell.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(cell.shear(nullptr, {}).is_ok());
  // The nearly elastic bed keeps ringing acoustically; averaging 100 samples over 0.05 s
  // (many periods of its slowest mode) leaves the static part.
  const auto& samples = cell.outputs().samples;
  ASSERT_GE(samples.size(), 90u);
  std::vector<double> fz(samples[0].plane_fz_n.size(), 0.0);
  for (const auto& smp : samples) {
    for (std::size_t k = 0; k < fz.size(); ++k) fz[k] += smp.plane_fz_n[k] / samples.size();
  }
  const auto& p = cell.system().particles();
  const auto& lid = cell.system().lid();
  const double w = cell.outputs().bin_width_m;
  int checked = 0;
  for (int k = 0; k < cell.outputs().bins; ++k) {
    const double zk = (k + 0.5) * w;
    if (zk < 2 * w || zk > lid.ref_z_m - 2 * w) continue;  // away from the wall layers
    double weight_above = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!is_wall(p.role[i]) && p.z[i] > zk) weight_above += p.mass[i] * s.gravity_mps2;
    }
    const double expected = weight_above + lid.load_n + lid.mass_kg * s.gravity_mps2;
    // Static equilibrium of everything above the plane; what is left of the ringing after
    // the average is below 1 % of the load.
    EXPECT_NEAR(fz[k], expected, 0.01 * expected) << "plane " << k;
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

TEST(ShearCell, SmallestGrainCannotCrossTheBottomWall) {
  // A 0.6 mm grain (the smallest the S presets can hold) dropped onto the 1.5 mm wall lattice:
  // it may fall into a gap but the backing plane at z = 0 stops it.
  Particles p;
  const double L = 0.006, dw = 1.5e-3;
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < 4; ++i)
      p.add((i + 0.5) * L / 4, (j + 0.5) * L / 4, dw / 2, dw / 2, 2500, Role::kBottomWall, 0);
  }
  p.add(L / 2, L / 2, 0.004, 0.3e-3, 2500, Role::kBulk, 0);  // above the centre of a gap
  p.vz.back() = -1.0;
  ContactLaw law;
  law.kn_npm = 8.1e5, law.kt_npm = 8.6e5;
  System s(p, L, L, law, 5e-8, 9.81, true);
  s.initialise();
  double zmin = 1;
  for (int k = 0; k < 200000; ++k) {
    s.step();
    zmin = std::min(zmin, s.particles().z.back());
  }
  EXPECT_GT(zmin, 0.3e-3 * 0.9);  // never deeper than its radius minus a tiny overlap
}

std::vector<double> positions(const ShearCell& c) {
  const auto& p = c.system().particles();
  std::vector<double> v(p.x.begin(), p.x.end());
  v.insert(v.end(), p.y.begin(), p.y.end());
  v.insert(v.end(), p.z.begin(), p.z.end());
  v.insert(v.end(), p.wx.begin(), p.wx.end());
  return v;
}

TEST(ShearCell, SnapshotThenRestoreGivesTheSameTrajectoryBitForBit) {
  const auto s = small_cell("L2");
  ShearCell a(s, 1);
  ASSERT_TRUE(a.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(a.shear(nullptr, {}, 500).is_ok());
  const auto snap = a.snapshot();
  ASSERT_TRUE(a.shear(nullptr, {}).is_ok());
  ShearCell b(s, 1);
  b.restore(snap);
  ASSERT_TRUE(b.shear(nullptr, {}).is_ok());
  EXPECT_TRUE(a.finished() && b.finished());
  EXPECT_EQ(positions(a), positions(b));
  ASSERT_EQ(a.outputs().intruder.size(), b.outputs().intruder.size());
  EXPECT_EQ(a.outputs().intruder.back().z_m, b.outputs().intruder.back().z_m);
  EXPECT_EQ(a.outputs().samples.back().plane_fz_n, b.outputs().samples.back().plane_fz_n);
}

// All-pairs check of the neighbour list: the first touching pair it lacks ("" if none), and the
// touching pairs seen (all, and those with the intruder).
struct ListCheck {
  std::string missing;
  int contacts = 0, intruder_contacts = 0;
};
ListCheck check_list(const System& sys) {
  const auto& p = sys.particles();
  const auto& nl = sys.neighbors();
  ListCheck c;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      if (is_wall(p.role[i]) && is_wall(p.role[j])) continue;
      const double dx = min_image(p.x[i] - p.x[j], sys.length());
      const double dy = min_image(p.y[i] - p.y[j], sys.width());
      const double dz = p.z[i] - p.z[j];
      const double r = p.radius[i] + p.radius[j];
      if (dx * dx + dy * dy + dz * dz >= r * r) continue;
      ++c.contacts;
      c.intruder_contacts += p.role[i] == Role::kIntruder || p.role[j] == Role::kIntruder;
      bool listed = false;
      for (auto k = nl.start[i]; k < nl.start[i + 1] && !listed; ++k)
        listed = std::size_t(nl.partner[k]) == j;
      for (auto k = nl.start[j]; k < nl.start[j + 1] && !listed; ++k)
        listed = std::size_t(nl.partner[k]) == i;
      if (!listed && c.missing.empty()) c.missing = std::to_string(i) + "-" + std::to_string(j);
    }
  }
  return c;
}

// The rebuild test measures displacements against each layer's mean streamwise drift (the lid
// drags the top of the column at u0, and testing absolute displacements rebuilt the list every
// few steps). Its bound is meant to be exact: no touching pair may ever be missing from the
// list. Checked against an all-pairs search after every step of sheared flow, with a big
// intruder (whose pairs span several layers) in the cell.
TEST(ShearCell, NeighbourListNeverMissesATouchingPair) {
  auto s = small_cell("L2");
  s.intruder_start_z_frac = 0.8;  // in the fast-sheared layers under the lid
  ShearCell cell(s, 2);
  ASSERT_TRUE(cell.prepare(nullptr, {}).is_ok());
  const auto& sys = cell.system();
  const long long r0 = sys.rebuilds();
  int checked_contacts = 0;
  const int steps = 600;
  for (int step = 0; step < steps; ++step) {
    ASSERT_TRUE(cell.shear(nullptr, {}, 1).is_ok());
    const auto c = check_list(sys);
    ASSERT_EQ(c.missing, "") << "touching pair missing at step " << step;
    checked_contacts += c.contacts;
  }
  EXPECT_GT(checked_contacts, steps * 200);  // about 650 grains in a dense bed: ~340 contacts
  EXPECT_GT(sys.rebuilds() - r0, 0);         // the list did have to be rebuilt under shear
}

// Multiple time stepping: a small intruder on sub-steps (dt from the bulk alone, about 2x the
// single-rate dt here) walks its own list row at every sub-step; the rebuild test bounds its
// motion over the sub-steps and its partners' travel within the step, and rolls the step back
// when the list may not have held. Checked like the test above, against an all-pairs search
// after every step, for its pairs and everyone else's; and the run ends bit for bit the same
// when restored from a snapshot halfway (the partners' averaged forces are part of the state).
TEST(ShearCell, SubSteppedIntruderNeverMissesAPairAndRestoresBitForBit) {
  auto s = small_cell("S1");
  s.intruder_start_z_frac = 0.8;  // in the fast-sheared layers under the lid
  s.intruder_substeps_auto = true;
  ShearCell cell(s, 2);
  ASSERT_GE(cell.scene().intruder_substeps, 2);
  ASSERT_GT(cell.scene().dt_s, 1.5 * ShearCell(small_cell("S1"), 1).scene().dt_s);
  ASSERT_TRUE(cell.prepare(nullptr, {}).is_ok());
  const auto& sys = cell.system();
  ASSERT_EQ(sys.intruder_substeps(), cell.scene().intruder_substeps);
  const long long r0 = sys.rebuilds();
  int intruder_contacts = 0;
  for (int step = 0; step < 800; ++step) {
    ASSERT_TRUE(cell.shear(nullptr, {}, 1).is_ok());
    const auto c = check_list(sys);
    ASSERT_EQ(c.missing, "") << "touching pair missing at step " << step;
    intruder_contacts += c.intruder_contacts;
  }
  // A small intruder rattles in the cage of larger grains: it touches one now and then.
  EXPECT_GT(intruder_contacts, 20);
  // Every rebuild of a sub-stepped run takes the step back and runs the sub-steps again.
  EXPECT_GT(sys.rebuilds() - r0, 5);
  const auto snap = cell.snapshot();
  ASSERT_TRUE(cell.shear(nullptr, {}, 300).is_ok());
  ShearCell b(s, 2);
  b.restore(snap);
  ASSERT_TRUE(b.shear(nullptr, {}, 300).is_ok());
  EXPECT_EQ(positions(cell), positions(b));
  EXPECT_EQ(cell.system().particles().wy, b.system().particles().wy);
}

// Reordering particles by cell at a rebuild (what a shear cell does) relabels them and may give
// a pair a new owner, whose stored tangential history must then change sign. Done right, the
// relabelled system follows the same trajectory up to rounding; a lost or wrongly signed
// history of a settled bed's contacts (xi ~ 1e-7 m) would move grains by far more within 50
// steps. From a settled small cell, the same state stepped with and without reordering.
// With sub-steps the intruder and its partners also carry the last step's forces and their
// partners' averaged forces into the next step: those must follow the relabelling too (a
// reordering that left forces behind moved the sub-stepped particles by far more than rounding).
void expect_reordering_changes_only_labels(const char* preset, int substeps) {
  auto s = small_cell(preset);
  s.intruder_substeps = substeps;
  ShearCell cell(s, 1);
  ASSERT_TRUE(cell.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(cell.shear(nullptr, {}, 200).is_ok());
  SystemState st = cell.snapshot().system;
  int with_history = 0;
  for (double h : st.list.hx) with_history += h != 0;
  ASSERT_GT(with_history, 50);        // a settled bed: contacts carry history into the reordering
  for (auto& z : st.ref_z) z += 1.0;  // both runs rebuild at their next step
  ContactLaw law;
  law.kn_npm = s.kn_npm, law.kt_npm = s.kt_npm, law.gamma_n = s.gamma_n, law.gamma_t = s.gamma_t;
  law.per_effective_mass = s.damping == Damping::kPerEffectiveMass, law.friction = s.friction;
  auto run = [&](bool reorder) {
    System t(st.p, s.length_m, s.width_m, law, cell.scene().dt_s, s.gravity_mps2, true);
    t.set_reorder(reorder);
    t.set_intruder_substeps(substeps);
    t.restore(st);
    for (int k = 0; k < 50; ++k) t.step();
    return t.particles();
  };
  const Particles a = run(false), b = run(true);
  EXPECT_NE(a.z, b.z);  // the labels did change
  auto sorted = [](Particles::Column v) {
    std::sort(v.begin(), v.end());
    return v;
  };
  for (auto field :
       {&Particles::z, &Particles::x, &Particles::vz, &Particles::wx, &Particles::wy}) {
    const auto sa = sorted(a.*field), sb = sorted(b.*field);
    double worst = 0, scale = 0;
    for (std::size_t i = 0; i < sa.size(); ++i)
      worst = std::max(worst, std::abs(sa[i] - sb[i])), scale = std::max(scale, std::abs(sa[i]));
    EXPECT_LT(worst, 1e-9 * scale) << preset << ", " << substeps << " sub-steps";
  }
  // The intruder is one particle: its own state, found by role, compares directly.
  auto intruder = [](const Particles& p) {
    std::size_t i = 0;
    while (p.role[i] != Role::kIntruder) ++i;
    return i;
  };
  const std::size_t ia = intruder(a), ib = intruder(b);
  for (auto field : {&Particles::x, &Particles::z, &Particles::vx, &Particles::vz})
    EXPECT_NEAR((a.*field)[ia], (b.*field)[ib], 1e-9 * std::abs((a.*field)[ia]) + 1e-15)
        << preset << ", " << substeps << " sub-steps";
}

TEST(ShearCell, ReorderingChangesOnlyLabelsAndRounding) {
  expect_reordering_changes_only_labels("L2", 1);
}

TEST(ShearCell, ReorderingChangesOnlyLabelsAndRoundingWithSubSteps) {
  expect_reordering_changes_only_labels("S1", 4);
}

// With several threads each one adds pair forces straight into the particles of its own range
// and hands the rest (pairs across a range boundary, and a big intruder's, owned by the big
// particle whatever the index) to their owners, and every sum keeps the order of one thread.
// A force lost, counted twice or added out of order would change the bits within 50 steps;
// done right, 2 and 3 threads give the 1-thread trajectory to the bit, plane sums included.
TEST(ShearCell, ThreadCountChangesNoBit) {
  const auto s = small_cell("L2");  // its 2.25 mm intruder is a big particle
  ShearCell cell(s, 1);
  ASSERT_TRUE(cell.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(cell.shear(nullptr, {}, 200).is_ok());
  const SystemState st = cell.snapshot().system;
  ContactLaw law;
  law.kn_npm = s.kn_npm, law.kt_npm = s.kt_npm, law.gamma_n = s.gamma_n, law.gamma_t = s.gamma_t;
  law.per_effective_mass = s.damping == Damping::kPerEffectiveMass, law.friction = s.friction;
  struct Run {
    Particles p;
    PlaneForces planes;
    long long rebuilds;
  };
  auto run = [&](int threads) {
    System t(st.p, s.length_m, s.width_m, law, cell.scene().dt_s, s.gravity_mps2, true);
    t.set_reorder(false);  // the same labels in every run, so fields compare index by index
    t.restore(st);
    t.set_threads(threads);
    Run r;
    r.planes.z0_m = 0.002, r.planes.dz_m = 0.002;
    r.planes.fx_n.assign(20, 0), r.planes.fz_n.assign(20, 0);
    for (int k = 0; k < 49; ++k) t.step();
    t.step(&r.planes);
    r.p = t.particles();
    r.rebuilds = t.rebuilds() - st.rebuilds;
    return r;
  };
  const Run a = run(1);
  EXPECT_GT(a.rebuilds, 0);  // the ranges were rebalanced at least once
  for (int threads : {2, 3}) {
    const Run b = run(threads);
    EXPECT_EQ(a.rebuilds, b.rebuilds) << threads;
    EXPECT_EQ(a.p.z, b.p.z) << threads;
    EXPECT_EQ(a.p.x, b.p.x) << threads;
    EXPECT_EQ(a.p.vz, b.p.vz) << threads;
    EXPECT_EQ(a.p.wy, b.p.wy) << threads;
    EXPECT_EQ(a.p.fz, b.p.fz) << threads;
    EXPECT_EQ(a.p.tx, b.p.tx) << threads;
    EXPECT_EQ(a.planes.fz_n, b.planes.fz_n) << threads;
    EXPECT_EQ(a.planes.fx_n, b.planes.fx_n) << threads;
  }
}

TEST(ShearCell, SameSeedSameRunAndAnotherSeedAnotherPacking) {
  auto run = [](std::uint64_t seed, int threads) {
    auto s = small_cell("M2");
    s.seed = seed;
    ShearCell c(s, threads);
    EXPECT_TRUE(c.prepare(nullptr, {}).is_ok());
    EXPECT_TRUE(c.shear(nullptr, {}).is_ok());
    return positions(c);
  };
  EXPECT_EQ(run(4, 1), run(4, 1));
  EXPECT_EQ(run(4, 2), run(4, 2));
  EXPECT_NE(run(4, 1), run(5, 1));
}

TEST(ShearCell, ScenePaysOnlyForWhatItNeeds) {
  auto mix = small_cell("M2");
  mix.friction = 0;
  ShearCell m(mix, 1);
  EXPECT_TRUE(m.system().neighbors().hx.empty());  // no tangential history
  ASSERT_TRUE(m.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(m.shear(nullptr, {}).is_ok());
  EXPECT_TRUE(m.outputs().intruder.empty());  // no intruder tracking in a mixture
  EXPECT_FALSE(m.outputs().samples.back().volume_small_m3.empty());

  ShearCell l(small_cell("L2"), 1);
  ASSERT_TRUE(l.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(l.shear(nullptr, {}).is_ok());
  EXPECT_FALSE(l.outputs().intruder.empty());
  EXPECT_TRUE(l.outputs().samples.back().volume_small_m3.empty());  // no concentration fields
}

TEST(ShearCell, IntruderStartsNearItsPresetHeight) {
  for (const char* name : {"S3", "L2"}) {
    auto s = small_cell(name);
    ShearCell c(s, 1);
    ASSERT_TRUE(c.prepare(nullptr, {}).is_ok());
    const double z = c.outputs().intruder.front().z_m;
    const double top = c.system().lid().ref_z_m;
    // "near": within 15 % of the column of the preset's z* (the settled bed is ~h tall).
    EXPECT_NEAR(z / top, s.intruder_start_z_frac, 0.15) << name;
  }
}

TEST(ShearCell, BlowUpStopsWithAReason) {
  auto s = small_cell("L2");
  s.dt_auto = false;
  s.dt_s = 2e-4;  // ten times past the explicit limit: the engine is not asked via check
  ShearCell c(s, 1);
  Status st = c.prepare(nullptr, {});
  ASSERT_FALSE(st.is_ok());
  EXPECT_EQ(st.code(), Code::kFailed);
  EXPECT_NE(st.message().find("numerical blow-up"), std::string::npos) << st.message();
}

// A job's progress fraction only grows: settling that runs past settle_s (the bed still
// ringing) holds it at the settling share instead of overshooting what shear then reports.
TEST(ShearCell, ProgressNeverStepsBack) {
  auto s = small_cell("L2");
  s.settle_s = 0.02;  // far too short for this bed to come to rest: settling runs long
  s.duration_s = 0.1;
  ShearCell cell(s, 1);
  std::vector<double> f;
  const ProgressSink sink = [&](const ProgressEvent& e) { f.push_back(e.fraction); };
  ASSERT_TRUE(cell.prepare(nullptr, sink).is_ok());
  ASSERT_TRUE(cell.shear(nullptr, sink).is_ok());
  ASSERT_GT(cell.outputs().settle_s, 1.5 * s.settle_s);  // it did settle longer
  ASSERT_GT(f.size(), 3u);
  for (std::size_t k = 1; k < f.size(); ++k) EXPECT_GE(f[k], f[k - 1]) << "event " << k;
  EXPECT_LE(f.back(), 1.0);
}

TEST(ShearCell, CancelStopsPromptly) {
  CancelToken cancel{true};
  ShearCell c(small_cell("L2"), 1);
  const Status st = c.prepare(&cancel, {});
  EXPECT_EQ(st.code(), Code::kCancelled);
}

}  // namespace
}  // namespace segscale::dem

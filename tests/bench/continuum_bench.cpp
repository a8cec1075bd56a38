// Error against run time for the continuum model (a benchmark, not a test): the baseline
// mixture (phibar_s = 0.5, t_end = 10 s) on a ladder of grids and tolerances, each solution's
// relative error in the small grains' centre of mass at t_end against a much finer reference
// (3200 cells, rtol 1e-11), and its wall time. Prints a table; with --plot DIR also writes a
// gnuplot data file and script (error_vs_time.dat, error_vs_time.gp).
//
//   continuum_bench [--phibar 0.5] [--plot DIR]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "engine/continuum/segregation_model.h"
#include "tests/bench/bench_args.h"

using namespace segscale;

int main(int argc, char** argv) {
  double phibar = 0.5;
  std::string plot_dir;
  bench::Args args("continuum_bench", "usage: continuum_bench [--phibar 0.5] [--plot DIR]\n",
                   {"--phibar", "--plot"});
  if (int rc = 0; !args.parse(argc, argv, rc)) return rc;
  // The mixture's mean small-grain fraction: strictly between none and all small grains.
  if (!args.number("--phibar", phibar, 0.01, 0.99)) return 2;
  plot_dir = args.text("--plot", "");
  ContinuumScene base;
  base.phibar_s = phibar;
  base.t_end_s = 10;
  base.output_times_s = {0, 10};
  auto com_at_end = [&](int cells, double rtol, double& wall) {
    ContinuumScene s = base;
    s.cells = cells;
    s.rtol = rtol;
    s.atol = rtol * 1e-4;
    // Best of three: the machines are shared and a single timing is noisy.
    wall = INFINITY;
    double com = NAN;
    for (int rep = 0; rep < 3; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      auto r = continuum::solve(s);
      wall = std::min(wall,
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      if (!r.is_ok()) {
        std::fprintf(stderr, "solve failed: %s\n", r.status().message().c_str());
        std::exit(4);
      }
      com = continuum::binned(r.value(), s).com_small_m.back();
    }
    return com;
  };
  double ref_wall = 0;
  const double ref = com_at_end(3200, 1e-11, ref_wall);
  std::printf(
      "# continuum baseline phibar_s = %.2f, t_end = 10 s; reference 3200 cells, rtol 1e-11 "
      "(%.3f s): COM_small = %.9g m\n",
      phibar, ref_wall, ref);
  std::printf("%-6s %-8s %-10s %s\n", "cells", "rtol", "wall_s", "rel_com_error");
  std::FILE* dat =
      plot_dir.empty() ? nullptr : std::fopen((plot_dir + "/error_vs_time.dat").c_str(), "w");
  for (double rtol : {1e-4, 1e-6, 1e-8}) {
    if (dat) std::fprintf(dat, "# rtol %g\n", rtol);
    for (int cells : {25, 50, 100, 200, 400, 800, 1600}) {
      double wall = 0;
      const double com = com_at_end(cells, rtol, wall);
      const double err = std::abs(com - ref) / ref;
      std::printf("%-6d %-8.0e %-10.4f %.3e\n", cells, rtol, wall, err);
      if (dat) std::fprintf(dat, "%g %g %d\n", wall, err, cells);
    }
    if (dat) std::fprintf(dat, "\n\n");
  }
  if (dat) {
    std::fclose(dat);
    std::ofstream gp(plot_dir + "/error_vs_time.gp");
    gp << "set terminal svg size 800,600\nset output 'error_vs_time.svg'\n"
          "set logscale xy\nset xlabel 'wall time (s)'\nset ylabel 'relative COM error'\n"
          "set title 'continuum model, baseline mixture: error against run time'\n"
          "plot 'error_vs_time.dat' index 0 w lp t 'rtol 1e-4', '' index 1 w lp t 'rtol 1e-6', "
          "'' index 2 w lp t 'rtol 1e-8'\n";
  }
  return 0;
}

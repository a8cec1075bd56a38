#include "api/cli/report.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>
#include <vector>

namespace segscale::cli {
namespace {

using nlohmann::json;

// The paper's values (MISSION.md sections 3, 5 and 6), printed as the paper writes them.
struct PaperLaw {
  const char* law;
  const char *A, *B, *range;
};
constexpr PaperLaw kPaperLaws[] = {
    {"pressure", "7.75 +- 0.28", "0.19 +- 0.05", "0.01 - 0.1"},
    {"inertial", "1.08 +- 0.03", "0.18 +- 0.04", "0.01 - 0.1"},
    {"stress", "3.27 +- 0.11", "0.18 +- 0.05", "not stated"},
};
struct PaperMixture {
  const char* name;
  double phibar;
  const char* eps;
};
constexpr PaperMixture kPaperMixtures[] = {
    {"M1", 0.25, "0.215 +- 0.040"}, {"M2", 0.50, "0.081 +- 0.064"}, {"M3", 0.75, "0.300 +- 0.107"}};

double num(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return NAN;
  return j[key].get<double>();
}
double num(const json& v) {
  return v.is_number() ? v.get<double>() : NAN;
}
// Tolerant readers: a summary from an older version, or a failed job's partial one, may lack a
// section or hold null; the report then shows "-" instead of stopping.
const json& sub(const json& j, const char* key) {
  static const json empty = json::object();
  return j.is_object() && j.contains(key) && !j[key].is_null() ? j[key] : empty;
}
std::string str(const json& j, const char* key, const std::string& dflt) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : dflt;
}
long long integer(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<long long>() : 0;
}

std::string fmt(const char* f, double a, double b = NAN) {
  char buf[96];
  if (!std::isfinite(a)) return "-";
  if (std::isfinite(b))
    std::snprintf(buf, sizeof buf, f, a, b);
  else
    std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

std::string pm(double v, double e) {
  if (!std::isfinite(v)) return "-";
  return std::isfinite(e) ? fmt("%.3g +- %.2g", v, e) : fmt("%.3g", v);
}

const json* result_of(const ReportInputs& in, const std::string& id) {
  auto it = in.result.find(id);
  return it == in.result.end() || it->second.is_null() ? nullptr : &it->second;
}

// The intruder job the single-run figures use: the paper's L2 (first replica), else the first
// intruder job with a result.
const json* reference_run(const ReportInputs& in) {
  const json* first = nullptr;
  const json jobs = in.campaign.value("jobs", json::object());
  for (const auto& id : jobs.value("intruder", json::array())) {
    const json* r = result_of(in, id.get<std::string>());
    if (!r) continue;
    if (!first) first = r;
    if (str(sub(*r, "scene"), "preset", "") == "L2") return r;
  }
  return first;
}

struct Dat {
  std::ofstream f;
  explicit Dat(const std::string& path) : f(path) { f.precision(8); }
  template <class... T>
  void row(const T&... v) {
    bool first = true;
    ((f << (first ? "" : " ") << v, first = false), ...);
    f << "\n";
  }
};

std::string na(double v) {
  std::ostringstream s;
  s.precision(8);
  if (std::isfinite(v))
    s << v;
  else
    s << "NaN";
  return s.str();
}

// --- the figures ---------------------------------------------------------------------------

const char* kTerm = "set terminal svg size %d,%d dynamic enhanced font 'Helvetica,11'\n";

std::string term(int w, int h) {
  char buf[128];
  std::snprintf(buf, sizeof buf, kTerm, w, h);
  return buf;
}

bool plot_profiles(const json& run, const std::string& dir) {
  const json& p = sub(run, "profiles");
  if (!p.is_object() || !p.contains("z_m")) return false;
  {
    Dat d(dir + "/profiles.dat");
    d.f << "# z_mm vx_mps gammadot_per_s p_pa tau_pa phi I (and their std)\n";
    const auto& z = p["z_m"];
    auto at = [&](const char* k, std::size_t i) {
      return p.contains(k) && i < p[k].size() ? na(num(p[k][i])) : std::string("NaN");
    };
    for (std::size_t i = 0; i < z.size(); ++i) {
      d.row(na(1e3 * num(z[i])), at("vx_mps", i), at("shear_rate_per_s", i), at("pressure_pa", i),
            at("shear_stress_pa", i), at("solids_fraction", i), at("inertial_number", i),
            at("vx_mps_std", i), at("shear_rate_per_s_std", i), at("pressure_pa_std", i),
            at("shear_stress_pa_std", i), at("solids_fraction_std", i),
            at("inertial_number_std", i));
    }
  }
  const double u0 = num(p["shear_fit"], "u0_mps"), lam = num(p["shear_fit"], "lambda_m");
  double h_mm = 1e3 * num(sub(run, "scene"), "height_m");
  if (!std::isfinite(h_mm)) h_mm = 75;
  const std::string zr = "[z=0:" + fmt("%g", h_mm) + "] ";
  std::ofstream g(dir + "/profiles.gp");
  g << term(1200, 760) << "set output 'profiles.svg'\n"
    << "set multiplot layout 2,3 title 'Background flow: " << str(sub(run, "scene"), "preset", "")
    << " (" << str(sub(run, "scene"), "scale", "") << " scale), time-averaged over the shear'\n"
    << "set ylabel 'z (mm)'\nset key bottom right\nset grid\nset yrange [0:" << h_mm * 1.05 << "]\n"
    << "set xlabel 'v_x (m/s)'\nplot 'profiles.dat' u 2:1:8 w xerrorlines pt 7 ps 0.4 t 'DEM'\n"
    << "set logscale x\nset format x '10^{%T}'\nset xlabel 'shear rate (1/s)'\n"
    << "plot 'profiles.dat' u 3:1 w lp pt 7 ps 0.4 t 'DEM'";
  if (std::isfinite(u0) && std::isfinite(lam))
    g << ", " << zr << "'+' u ((" << u0 << "/" << lam << ")*exp(1e-3*$1/" << lam
      << ")):1 w l lw 2 t 'fit, {/Symbol l} = " << fmt("%.2f", 1e3 * lam) << " mm'";
  g << ", " << zr
    << "'+' u ((9.49e-6/6.09e-3)*exp(1e-3*$1/6.09e-3)):1 w l dt 2 lw 2 t 'paper fit'\n"
    << "unset logscale x\nset format x '%g'\nset xtics rotate by -30\nset xlabel 'p (Pa)'\n"
    << "plot 'profiles.dat' u 4:1:10 w xerrorlines pt 7 ps 0.4 t 'DEM'\n"
    << "set xlabel '{/Symbol t} (Pa)'\n"
    << "plot 'profiles.dat' u 5:1:11 w xerrorlines pt 7 ps 0.4 t 'DEM'\n"
    << "set xlabel '{/Symbol F}'\n"
    << "plot 'profiles.dat' u 6:1:12 w xerrorlines pt 7 ps 0.4 t 'DEM'\n"
    << "set logscale x\nset xtics norotate\nset xlabel 'I'\nset object 1 rect from 0.01,graph 0 to "
       "0.1,graph 1 "
       "fc rgb '#dddddd' fs solid 0.5 behind\n"
    << "plot 'profiles.dat' u 7:1 w lp pt 7 ps 0.4 t 'DEM (shaded: 0.01 < I < 0.1)'\n"
    << "unset multiplot\n";
  return true;
}

bool plot_trajectories(const ReportInputs& in, const std::string& dir) {
  std::ofstream g(dir + "/trajectories.gp");
  g << term(1000, 640) << "set output 'trajectories.svg'\n"
    << "set title 'Intruder trajectories and checkpoints (paper Fig. 3); shaded: analysed band'\n"
    << "set xlabel 't (s)'\nset ylabel 'z* = z / h (h = height_m; the settled bed stands a little "
       "higher)'\nset grid\nset key outside right\n"
    << "set object 1 rect from graph 0,first 0.47 to graph 1,first 0.87 fc rgb '#eeeeee' "
       "fs solid 0.5 behind\nplot ";
  int k = 0;
  const json jobs = in.campaign.value("jobs", json::object());
  for (const auto& id : jobs.value("intruder", json::array())) {
    const json* r = result_of(in, id.get<std::string>());
    if (!r || !(*r).contains("intruder")) continue;
    const json& it = sub(*r, "intruder");
    const double h = num(sub(*r, "scene"), "height_m");
    const std::string name = str(sub(*r, "scene"), "preset", "run") + "_s" +
                             std::to_string(integer(sub(*r, "scene"), "seed"));
    {
      Dat d(dir + "/trajectory_" + name + ".dat");
      for (std::size_t i = 0; i < it["t_s"].size() && i < it["z_m"].size(); ++i)
        d.row(na(num(it["t_s"][i])), na(num(it["z_m"][i]) / h));
      d.f << "\n\n";  // index 1: the checkpoints
      for (const auto& c : it.value("checkpoints", json::array()))
        d.row(na(num(c, "t_mid_s")), na(num(c, "z_mid_m") / h));
    }
    const std::string title = str(sub(*r, "scene"), "preset", "run") + " seed " +
                              std::to_string(integer(sub(*r, "scene"), "seed"));
    g << (k ? ", " : "") << "'trajectory_" << name << ".dat' i 0 w l lc " << k + 1 << " t '"
      << title << "'";
    if (!it.value("checkpoints", json::array()).empty())
      g << ", '' i 1 w p pt 7 ps 0.5 lc " << k + 1 << " notitle";
    ++k;
  }
  g << "\n";
  return k > 0;
}

bool plot_collapse(const json& an, const std::string& dir) {
  const json& pts = an["points"];
  if (!pts.is_object()) return false;
  std::ofstream g(dir + "/collapse.gp");
  g << term(1300, 800) << "set output 'collapse.svg'\n"
    << "set multiplot layout 2,3 title 'Scaling collapse (paper Fig. 5): all checkpoints of "
       "all intruder runs'\nset grid\n";
  int n = 0;
  for (const auto& pl : kPaperLaws) {
    if (!pts.contains(pl.law)) {
      g << "set multiplot next\n";
      continue;
    }
    const json& fit = an["fits"][pl.law];
    const double A = num(fit, "A"), B = num(fit, "B");
    const std::string law = pl.law;
    {
      Dat d(dir + "/collapse_" + law + ".dat");
      d.f << "# R I x y model relative_error\n";
      const json& lp = pts[pl.law];
      for (std::size_t i = 0; i < lp["x"].size(); ++i) {
        const double R = num(pts["size_ratio"][i]), x = num(lp["x"][i]);
        d.row(na(R), na(num(pts["inertial_number"][i])), na(x), na(num(lp["y"][i])),
              na(A * std::pow(R - 1, B) * x), na(num(lp["relative_error"][i])));
      }
    }
    g << "set logscale xy\nset xlabel 'A (R-1)^B x (" << law << " law)'\n"
      << "set ylabel '" << (law == "inertial" ? "|w| / (g dbar)^{1/2}" : "|w| (m/s)") << "'\n"
      << "set key top left\nplot 'collapse_" << law
      << ".dat' u 5:4:1 w p pt 7 ps 0.5 lc palette t 'DEM (colour: R)', x w l lw 2 lc rgb "
         "'black' t 'y = x'\n"
      << "unset logscale xy\n";
    ++n;
  }
  for (const auto& pl : kPaperLaws) {
    if (!pts.contains(pl.law)) {
      g << "set multiplot next\n";
      continue;
    }
    const std::string law = pl.law;
    {
      Dat d(dir + "/bins_" + law + ".dat");
      d.f << "# I_mid mean p10 p90 n\n";
      for (const auto& b : an["validity"][pl.law].value("bins", json::array()))
        d.row(na(std::sqrt(num(b, "I_lo") * num(b, "I_hi"))), na(num(b, "mean")), na(num(b, "p10")),
              na(num(b, "p90")), na(num(b, "n")));
    }
    const double tol = num(an["validity"][pl.law], "tolerance");
    const double lo = num(an["validity"][pl.law], "I_lo"), hi = num(an["validity"][pl.law], "I_hi");
    g << "set logscale x\nset xlabel 'I'\nset ylabel 'relative error (w_{DEM} - w) / w_{DEM}'\n"
      << "set yrange [-2:1.5]\nset key bottom left\n";
    if (std::isfinite(lo) && std::isfinite(hi))
      g << "set object 2 rect from " << lo << ",graph 0 to " << hi
        << ",graph 1 fc rgb '#ccebc5' fs solid 0.5 behind\n";
    else
      g << "unset object 2\n";
    g << "plot 'collapse_" << law << ".dat' u 2:6 w p pt 7 ps 0.3 lc rgb '#999999' t 'samples', "
      << "'bins_" << law << ".dat' u 1:2:3:4 w yerrorlines pt 5 lw 2 t 'bin mean, p10-p90', " << tol
      << " w l dt 2 lc rgb 'black' t 'tolerance (green: valid range)', " << -tol
      << " w l dt 2 lc rgb 'black' notitle\nunset yrange\nunset logscale x\n";
  }
  g << "unset multiplot\n";
  return n > 0;
}

bool plot_mixtures(const ReportInputs& in, const std::string& dir) {
  const json jobs = in.campaign.value("jobs", json::object());
  const json mix = jobs.value("mixture", json::object());
  const json cmp = jobs.value("compare", json::object());
  std::ofstream g(dir + "/mixtures.gp");
  g << term(1300, 800) << "set output 'mixtures.svg'\n"
    << "set multiplot layout 2,3 title 'Continuum model against DEM (paper Fig. 6): small-grain "
       "concentration at the first and last output times, and centre-of-mass displacement'\n"
    << "set grid\n";
  int n = 0;
  std::vector<std::string> names;
  for (const auto& [m, id] : mix.items()) names.push_back(m);
  for (const auto& m : names) {
    const json* dem = result_of(in, mix[m].get<std::string>());
    const json* cm = cmp.contains(m) ? result_of(in, cmp[m].get<std::string>()) : nullptr;
    if (!dem || !cm || !(*dem).contains("concentration") || !(*cm).contains("continuum")) {
      g << "set multiplot next\n";
      continue;
    }
    const json& dc = sub(*dem, "concentration");
    const json& cc = sub(sub(*cm, "continuum"), "concentration");
    const std::size_t nt = dc["t_s"].size();
    if (nt == 0 || cc["t_s"].empty()) continue;
    // The continuum output starts at t = 0 and then has the DEM's sampling times: pair by time.
    auto cm_at = [&](double t) {
      std::size_t best = 0;
      for (std::size_t k = 1; k < cc["t_s"].size(); ++k) {
        if (std::abs(num(cc["t_s"][k]) - t) < std::abs(num(cc["t_s"][best]) - t)) best = k;
      }
      return best;
    };
    {
      Dat d(dir + "/mixture_" + m + ".dat");
      for (std::size_t t : {std::size_t(0), nt - 1}) {
        const std::size_t tc = cm_at(num(dc["t_s"][t]));
        d.f << "# t = " << num(dc["t_s"][t]) << " s: z_mm phi_dem\n";
        for (std::size_t k = 0; k < dc["z_m"].size(); ++k)
          d.row(na(1e3 * num(dc["z_m"][k])), na(num(dc["phi_small"][t][k])));
        d.f << "\n\n";
        d.f << "# t = " << num(cc["t_s"][tc]) << " s: z_mm phi_cm\n";
        for (std::size_t k = 0; k < cc["z_m"].size(); ++k)
          d.row(na(1e3 * num(cc["z_m"][k])), na(num(cc["phi_small"][tc][k])));
        d.f << "\n\n";
      }
      d.f << "# t_s dz_small_dem_mm dz_small_cm_mm (from the first DEM sample)\n";
      const std::size_t c0i = cm_at(num(dc["t_s"][0]));
      const double d0 = num(dc["com_small_m"][0]), c0 = num(cc["com_small_m"][c0i]);
      for (std::size_t t = 0; t < nt; ++t)
        d.row(na(num(dc["t_s"][t])), na(1e3 * (num(dc["com_small_m"][t]) - d0)),
              na(1e3 * (num(cc["com_small_m"][cm_at(num(dc["t_s"][t]))]) - c0)));
    }
    const double phibar = num(sub(*dem, "scene"), "small_fraction");
    const double t_last = num(dc["t_s"][nt - 1]);
    g << "set title '" << m << " ({/Symbol f}_s = " << fmt("%.2f", phibar)
      << "), eps = " << fmt("%.3f", num((*cm)["eps"], "mean")) << "'\n"
      << "set xlabel '{/Symbol f}_s'\nset ylabel 'z (mm)'\nset xrange [0:1]\nset key top right\n"
      << "plot 'mixture_" << m << ".dat' i 0 u 2:1 w p pt 7 ps 0.5 lc 1 t 'DEM, first sample', "
      << "'' i 1 u 2:1 w l lc 1 t 'CM', '' i 2 u 2:1 w p pt 5 ps 0.5 lc 2 t 'DEM t = "
      << fmt("%.2g", t_last) << " s', '' i 3 u 2:1 w l lw 2 lc 2 t 'CM'\nunset xrange\n";
    ++n;
  }
  for (std::size_t i = names.size(); i < 3; ++i) g << "set multiplot next\n";
  for (const auto& m : names) {
    if (!std::filesystem::exists(dir + "/mixture_" + m + ".dat")) {
      g << "set multiplot next\n";
      continue;
    }
    g << "set title '" << m << ": centre of mass of the small grains'\n"
      << "set xlabel 't (s)'\nset ylabel 'COM_s(t) - COM_s(0) (mm)'\nset key bottom left\n"
      << "plot 'mixture_" << m << ".dat' i 4 u 1:2 w lp pt 7 ps 0.4 t 'DEM', '' i 4 u 1:3 w l lw "
      << "2 t 'continuum model'\n";
  }
  g << "unset multiplot\n";
  return n > 0;
}

// Runs argv (its program found on PATH) in dir, its stderr into the file log there, without a
// shell: a quote or a space in the folder's name is just a character (a `cd '...' && gnuplot`
// command line broke on a quote in it). The exit status, or kNotFound when the program is not
// installed, or -1 when it could not be started or did not exit.
constexpr int kNotFound = 127;
int run_in(const std::string& dir, const std::vector<std::string>& argv, const std::string& log) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  if (posix_spawn_file_actions_init(&fa) != 0) return -1;
  int rc = posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  if (rc == 0)
    rc = posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (rc == 0) rc = posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  if (rc == 0) rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc == ENOENT) return kNotFound;
  if (rc != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

ReportOutputs write_report(const ReportInputs& in, const std::string& plot_dir, std::ostream& out) {
  ReportOutputs ro;
  const json& c = in.campaign;
  const json res = c.value("result", json::object());
  const json* an = result_of(in, c.value("jobs", json::object()).value("analysis", ""));

  // Run figures: what the campaign cost, so every number below stands against its run time.
  double wall = 0, psteps = 0;
  int dem_jobs = 0;
  for (const auto& [id, r] : in.result) {
    if (!r.is_object() || !r.contains("run")) continue;
    wall += num(r["run"], "wall_s") > 0 ? num(r["run"], "wall_s") : 0;
    if (r.value("kind", "") == "dem") {
      ++dem_jobs;
      const double steps = num(r["run"], "steps"), np = num(r["run"], "particles");
      if (std::isfinite(steps) && std::isfinite(np)) psteps += steps * np;
    }
  }
  out << "segscale campaign " << c.value("id", "?") << ": scale " << c.value("scale", "?") << ", "
      << c.value("replicas", 0) << " replica(s) per intruder case, state " << c.value("state", "?")
      << "\n"
      << "  " << dem_jobs << " dem jobs, " << fmt("%.3g", psteps) << " particle-steps, "
      << fmt("%.0f", wall) << " s of job wall time in all\n";
  for (const auto& note : c.value("notes", json::array()))
    out << "  note: " << note.get<std::string>() << "\n";

  const int samples = an ? (*an).value("samples", 0) : 0;
  out << "\nScaling laws y = A (R-1)^B x, fitted over " << samples
      << " checkpoints of the intruder runs\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-9s %-18s %-18s | %-16s %-16s\n", "law", "A (segscale)",
                "B (segscale)", "A (paper)", "B (paper)");
  out << line;
  const json fits = res.value("fits", json::object());
  const json val = res.value("validity", json::object());
  for (const auto& pl : kPaperLaws) {
    const json f = fits.value(pl.law, json::object());
    std::string a = pm(num(f, "A"), num(f, "A_err")), b = pm(num(f, "B"), num(f, "B_err"));
    if (f.value("fitted", true) == false) a = "not fitted", b = "";
    std::snprintf(line, sizeof line, "  %-9s %-18s %-18s | %-16s %-16s\n", pl.law, a.c_str(),
                  b.c_str(), pl.A, pl.B);
    out << line;
    if (f.value("fitted", true) == false && f.contains("reason"))
      out << "            (" << f["reason"].get<std::string>() << ")\n";
  }
  out << "\nI-range of validity: widest run of I-bins with |mean relative error| <= tolerance\n";
  std::snprintf(line, sizeof line, "  %-9s %-24s %-10s | %-12s\n", "law", "segscale", "tolerance",
                "paper");
  out << line;
  for (const auto& pl : kPaperLaws) {
    const json v = val.value(pl.law, json::object());
    const double lo = num(v, "I_lo"), hi = num(v, "I_hi");
    const std::string r =
        std::isfinite(lo) ? fmt("%.3g", lo) + " - " + fmt("%.3g", hi) : std::string("none found");
    std::snprintf(line, sizeof line, "  %-9s %-24s %-10s | %-12s\n", pl.law, r.c_str(),
                  fmt("%.2g", num(v, "tolerance")).c_str(), pl.range);
    out << line;
  }
  out << "\nMixtures: continuum model against DEM, eps = (dz_DEM - dz_CM) / dz_DEM of the small "
         "grains' COM\n";
  std::snprintf(line, sizeof line, "  %-4s %-8s %-18s %-22s | %-16s\n", "case", "phibar_s",
                "eps (segscale)", "interface in band", "eps (paper)");
  out << line;
  const json mixes = res.value("mixtures", json::object());
  for (const auto& pm_ : kPaperMixtures) {
    const json m = mixes.value(pm_.name, json::object());
    std::snprintf(line, sizeof line, "  %-4s %-8.2f %-18s %-22s | %-16s\n", pm_.name, pm_.phibar,
                  pm(num(m, "eps_mean"), num(m, "eps_std")).c_str(),
                  fmt("%.0f %% of the time", 100 * num(m, "interface_in_band_fraction")).c_str(),
                  pm_.eps);
    out << line;
  }
  if (const json* ref = reference_run(in)) {
    const json& f = sub(sub(*ref, "profiles"), "shear_fit");
    out << "\nBackground shear profile gammadot = (u0/lambda) exp(z/lambda), from "
        << str(sub(*ref, "scene"), "preset", "?") << " (seed "
        << integer(sub(*ref, "scene"), "seed") << ")\n";
    std::snprintf(line, sizeof line, "  %-9s %-22s | %-22s\n", "", "segscale", "paper");
    out << line;
    std::snprintf(line, sizeof line, "  %-9s %-22s | %-22s\n", "lambda_m",
                  pm(num(f, "lambda_m"), num(f, "lambda_err")).c_str(), "6.09e-3 +- 0.27e-3");
    out << line;
    std::snprintf(line, sizeof line, "  %-9s %-22s | %-22s\n", "u0_mps",
                  pm(num(f, "u0_mps"), num(f, "u0_err")).c_str(), "9.49e-6 +- 5.00e-6");
    out << line;
    std::snprintf(line, sizeof line, "  %-9s %-22s | %-22s\n", "R^2",
                  fmt("%.3f", num(f, "r_squared")).c_str(), "0.976");
    out << line;
  }

  if (plot_dir.empty()) return ro;
  std::error_code ec;
  std::filesystem::create_directories(plot_dir, ec);
  if (ec) {
    ro.plot_problem = "cannot create " + plot_dir + ": " + ec.message();
    return ro;
  }
  std::vector<std::string> scripts;
  if (const json* ref = reference_run(in); ref && plot_profiles(*ref, plot_dir))
    scripts.push_back("profiles");
  if (plot_trajectories(in, plot_dir)) scripts.push_back("trajectories");
  if (an && plot_collapse(*an, plot_dir)) scripts.push_back("collapse");
  if (plot_mixtures(in, plot_dir)) scripts.push_back("mixtures");
  for (const auto& s : scripts) {
    const int rc = run_in(plot_dir, {"gnuplot", s + ".gp"}, s + ".log");
    if (rc == kNotFound) {
      ro.plot_problem =
          "gnuplot is not installed (apt-get install gnuplot-nox); the scripts are in " + plot_dir;
      return ro;
    }
    if (rc == 0 && std::filesystem::file_size(plot_dir + "/" + s + ".svg", ec) > 0)
      ro.plots.push_back(plot_dir + "/" + s + ".svg");
    else
      ro.plot_problem += "gnuplot failed on " + s + ".gp (see " + plot_dir + "/" + s + ".log); ";
  }
  return ro;
}

}  // namespace segscale::cli

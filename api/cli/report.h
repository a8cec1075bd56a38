// The report of a finished campaign: the table a user compares with the paper (fitted A and B
// of each scaling law with errors, each law's I-range of validity, the mixtures' continuum
// errors eps, the background shear profile), each beside the paper's value, and the paper's
// figures redrawn with gnuplot (Debian's gnuplot-nox) as SVG: background profiles (Fig. 1b-f),
// intruder trajectories with checkpoints (Fig. 3), the scaling collapse with relative errors
// (Fig. 5), continuum against DEM concentration (Fig. 6).
// Pure over JSON: the campaign document and its jobs' summaries come in (the CLI fetches them
// from the daemon), text and files go out.
#pragma once

#include <iosfwd>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

namespace segscale::cli {

struct ReportInputs {
  nlohmann::json campaign;                       // GET /v1/campaigns/{id}
  std::map<std::string, nlohmann::json> result;  // job id -> GET /v1/jobs/{id}/result
};

struct ReportOutputs {
  std::vector<std::string> plots;  // SVG files written
  std::string plot_problem;        // why plots are missing, if they are
};

// Prints the table on out; with plot_dir non-empty writes the data, the gnuplot scripts and
// (when gnuplot is on PATH) the SVGs there.
ReportOutputs write_report(const ReportInputs& in, const std::string& plot_dir, std::ostream& out);

}  // namespace segscale::cli

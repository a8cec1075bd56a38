// Result JSON of INTERFACE.md ("summary.json and GET /v1/jobs/{id}/result"): a dem job's
// sections (run, stability, profiles, intruder or concentration, error), the raw outputs, and
// the analysis sections (fits, validity). Sections appear only when the job has them.
#pragma once

#include <nlohmann/json.hpp>

#include "engine/analysis/study.h"
#include "server/jobs/continuum_job.h"
#include "server/jobs/dem_job.h"

namespace segscale::api {

nlohmann::json dem_summary_json(const server::DemJobResult& r);
nlohmann::json dem_raw_json(const dem::DemOutputs& raw);
nlohmann::json study_json(const analysis::StudyResult& s);
nlohmann::json profile_json(const analysis::Profile& p);
// The time-averaged profile a dem summary carries (NaN where it has null).
analysis::Profile profile_from_summary(const nlohmann::json& summary);
nlohmann::json continuum_summary_json(const server::ContinuumJobResult& r);
nlohmann::json concentration_json(const analysis::ConcentrationField& c);

// Reads the intruder checkpoints and size ratio back from a dem summary; false if it has none.
bool intruder_run_from_summary(const nlohmann::json& summary, analysis::IntruderRun& out);

}  // namespace segscale::api

// JSON <-> scene mapping for the public API (INTERFACE.md "Scenes"). Parsing checks the shape
// (types, unknown keys, enum names, non-finite numbers, each problem with its JSON path), then
// runs the engine's physical validation; the result is a complete scene with every default
// filled in. to_json() writes the canonical form, which parses back to the same scene.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <variant>

#include "engine/core/status.h"
#include "engine/scene/continuum_scene.h"
#include "engine/scene/dem_scene.h"
#include "engine/scene/stability.h"

namespace segscale::api {

// Job kinds that work on other jobs' results rather than simulate (INTERFACE.md "Scenes").
// Job references are job ids for the daemon; `segscale run` reads them as run folders.
struct AnalysisRequest {
  std::vector<std::string> jobs;  // finished intruder dem jobs
  double tolerance = 0.3;         // |binned mean relative error| allowed inside the I-range
  int min_samples = 5;            // per I bin
};

struct CompareRequest {
  std::string dem_job;          // a finished dem mixture job
  std::string analysis_job;     // optional: take A1, B1 from its pressure-law fit
  double A1 = 7.75, B1 = 0.19;  // used when no analysis_job is given (the paper's fit)
  std::string shear = "dem";    // "dem": the dem job's fitted shear profile; "paper"
  double I_lo = 0.01, I_hi = 0.1;
};

using Scene = std::variant<DemScene, ContinuumScene, AnalysisRequest, CompareRequest>;

// Parses and validates any scene kind. Invalid input: kInvalidArgument with every problem.
Result<Scene> parse_scene(const nlohmann::json& j);
// Parses JSON text first; malformed text is a problem on field "" with the parser's message.
Result<Scene> parse_scene_text(const std::string& text);

nlohmann::json to_json(const DemScene& scene);
nlohmann::json to_json(const ContinuumScene& scene);
nlohmann::json to_json(const AnalysisRequest& request);
nlohmann::json to_json(const CompareRequest& request);
nlohmann::json to_json(const Scene& scene);
nlohmann::json to_json(const StabilityReport& report);

// The problems of a failed Status as a JSON array of {field, value, allowed, message}.
nlohmann::json problems_json(const Status& status);

// Every dem field name accepted in a scene or in its overrides.
const std::vector<std::string>& dem_field_names();

// OpenAPI 3 component schemas of the scenes (DemScene and its DemOverrides, ContinuumScene,
// AnalysisScene, CompareScene, and Scene: one of them by kind), built from the parser's own
// field tables.
// Types and enums only: the physical ranges are the engine's validation, reported per field.
nlohmann::json scene_schemas();

}  // namespace segscale::api

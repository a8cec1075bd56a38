// Result JSON <-> HDF5. A summary (any job kind) is flattened into a self-describing HDF5
// document: every numeric array becomes a dataset at its JSON path (arrays of arrays become 2D
// datasets), single numbers become one-value datasets, strings and the scene become file
// attributes. Units follow from the name suffix, which by segscale's naming rule carries them
// (_m, _s, _pa, _mps, _per_s, _n, _m3, _kgm3, _mps2); descriptions come from a table of the
// public names. The reverse mapping gives back the summary's numbers for round trips.
#pragma once

#include <nlohmann/json.hpp>

#include "storage/h5_document.h"

namespace segscale::api {

// raw: optional raw DEM outputs (dem_raw_json) stored under /raw.
storage::Document summary_document(const nlohmann::json& summary, const nlohmann::json* raw);
// The numeric content of a document as JSON (paths -> arrays), plus its attributes.
nlohmann::json document_json(const storage::Document& doc);

// The unit a name carries, "1" for dimensionless names, "" when it says none.
std::string unit_of(const std::string& name);

}  // namespace segscale::api

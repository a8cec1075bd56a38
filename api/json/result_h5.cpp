#include "api/json/result_h5.h"

#include <cmath>
#include <map>

namespace segscale::api {
namespace {

using nlohmann::json;

const std::map<std::string, std::string>& descriptions() {
  static const std::map<std::string, std::string> d = {
      {"z_m", "height of the bin centre above the bottom wall"},
      {"vx_mps", "mean streamwise velocity of the bulk grains in the bin"},
      {"shear_rate_per_s", "shear rate |d vx/dz| by central differences of bin means"},
      {"pressure_pa", "normal contact force across the bin-centre plane per area"},
      {"shear_stress_pa", "shear contact force across the bin-centre plane per area"},
      {"solids_fraction", "solids volume fraction of the bin from spherical caps"},
      {"inertial_number", "I = gammadot dbar / sqrt(p / rho)"},
      {"t_s", "time since the start of shear (dem) or of the model (continuum)"},
      {"w_seg_mps", "segregation velocity between checkpoints (signed)"},
      {"z_mid_m", "mid height between two checkpoints"},
      {"phi_small", "small-particle volume fraction [time][bin]"},
      {"com_small_m", "centre of mass of the small species"},
      {"com_large_m", "centre of mass of the large species"},
      {"interface_m", "height of the largest |d phi_small / dz|"},
      {"eps", "(dz_DEM - dz_CM) / dz_DEM of the small species' COM displacement"},
  };
  return d;
}

std::string describe(const std::string& path) {
  const auto leaf = path.substr(path.rfind('/') + 1);
  std::string base = leaf;
  for (const char* suffix : {"_std", "_err"}) {
    if (base.size() > 4 && base.compare(base.size() - 4, 4, suffix) == 0)
      base.resize(base.size() - 4);
  }
  auto it = descriptions().find(base);
  std::string d = it != descriptions().end()
                      ? it->second
                      : "value of " + path + " in the job summary (INTERFACE.md)";
  if (leaf != base)
    d += leaf.substr(base.size()) == "_std" ? " (standard deviation)" : " (standard error)";
  return d;
}

bool all_numbers(const json& a) {
  for (const auto& x : a) {
    if (!x.is_number() && !x.is_null()) return false;
  }
  return true;
}

double num(const json& x) {
  return x.is_number() ? x.get<double>() : NAN;
}

void flatten(const json& j, const std::string& path, storage::Document& doc) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) flatten(v, path + "/" + k, doc);
  } else if (j.is_array()) {
    if (all_numbers(j)) {
      std::vector<double> v;
      for (const auto& x : j) v.push_back(num(x));
      doc.add(path, v, unit_of(path), describe(path));
    } else if (!j.empty() && j[0].is_array()) {
      std::vector<std::vector<double>> rows;
      bool numeric = true;
      for (const auto& r : j) {
        numeric = numeric && r.is_array() && all_numbers(r);
        std::vector<double> row;
        if (numeric)
          for (const auto& x : r) row.push_back(num(x));
        rows.push_back(std::move(row));
      }
      if (numeric)
        doc.add_2d(path, rows, unit_of(path), describe(path));
      else
        doc.attributes[path.substr(1)] = j.dump();
    } else if (!j.empty() && j[0].is_object()) {
      // An array of records (checkpoints, bins): one column per field.
      std::map<std::string, std::vector<double>> cols;
      for (const auto& r : j) {
        for (const auto& [k, v] : r.items()) {
          if (v.is_number() || v.is_null()) cols[k].push_back(num(v));
        }
      }
      for (auto& [k, v] : cols) doc.add(path + "/" + k, v, unit_of(k), describe(path + "/" + k));
    } else {
      doc.attributes[path.substr(1)] = j.dump();
    }
  } else if (j.is_number()) {
    doc.add(path, {j.get<double>()}, unit_of(path), describe(path));
  } else if (j.is_string() || j.is_boolean()) {
    doc.attributes[path.substr(1)] = j.is_string() ? j.get<std::string>() : j.dump();
  }
}

}  // namespace

std::string unit_of(const std::string& path) {
  std::string n = path.substr(path.rfind('/') + 1);
  for (const char* suffix : {"_std", "_err"}) {
    if (n.size() > 4 && n.compare(n.size() - 4, 4, suffix) == 0) n.resize(n.size() - 4);
  }
  const std::pair<const char*, const char*> table[] = {
      {"_per_s", "1/s"}, {"_mps2", "m/s^2"}, {"_mps", "m/s"}, {"_kgm3", "kg/m^3"},
      {"_npm", "N/m"},   {"_m3", "m^3"},     {"_m2", "m^2"},  {"_pa", "Pa"},
      {"_kg", "kg"},     {"_n", "N"},        {"_m", "m"},     {"_s", "s"},
  };
  for (const auto& [suffix, unit] : table) {
    const std::string s = suffix;
    if (n.size() > s.size() && n.compare(n.size() - s.size(), s.size(), s) == 0) return unit;
  }
  for (const char* exact : {"A", "B", "tolerance", "count", "samples", "n", "n_samples", "eps",
                            "mean", "p10", "p90", "I_lo", "I_hi", "r_squared"}) {
    if (n == exact) return "1";
  }
  for (const char* part : {"solids_fraction", "inertial_number", "phi_small", "fraction",
                           "restitution", "zeta", "omega_dt", "tc_over_dt", "stability"}) {
    if (n.find(part) != std::string::npos) return "1";
  }
  return "";
}

storage::Document summary_document(const json& summary, const json* raw) {
  storage::Document doc;
  doc.attributes["software_version"] = "segscale 0.1.0";
  doc.attributes["format"] = "segscale result v1: datasets mirror the summary JSON paths";
  if (summary.contains("scene")) doc.attributes["scene_json"] = summary["scene"].dump();
  doc.attributes["summary_json"] = summary.dump();
  for (const auto& [k, v] : summary.items()) {
    if (k == "scene") continue;
    flatten(v, "/" + k, doc);
  }
  if (raw) flatten(*raw, "/raw", doc);
  return doc;
}

json document_json(const storage::Document& doc) {
  json j = json::object();
  for (const auto& d : doc.datasets) {
    if (d.shape.size() == 2) {
      json rows = json::array();
      for (std::size_t r = 0; r < d.shape[0]; ++r) {
        json row = json::array();
        for (std::size_t c = 0; c < d.shape[1]; ++c) row.push_back(d.data[r * d.shape[1] + c]);
        rows.push_back(row);
      }
      j[d.path] = rows;
    } else {
      j[d.path] = d.data;
    }
  }
  j["attributes"] = doc.attributes;
  return j;
}

}  // namespace segscale::api

// Self-describing HDF5 result files. A Document is a set of named datasets (1D or 2D doubles),
// each with its units and a description stored as attributes, plus string attributes on the
// file itself (the scene JSON, the software version, ...), so that h5dump or h5py users
// understand a file without segscale. Datasets of 64 values or more are chunked and deflated.
// Files are written under a temporary name and renamed (atomic_file.h). All HDF5 calls of the
// process go through one mutex: the library build Debian ships is not thread-safe.
#pragma once

#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include "engine/core/status.h"

namespace segscale::storage {

struct Dataset {
  std::string path;                // e.g. "/profiles/pressure_pa"
  std::vector<std::size_t> shape;  // {n} or {rows, cols}
  std::vector<double> data;        // row-major
  std::string units;               // e.g. "Pa", "1" for dimensionless
  std::string description;
};

struct Document {
  std::map<std::string, std::string> attributes;
  std::vector<Dataset> datasets;

  void add(const std::string& path, std::vector<double> v, const std::string& units,
           const std::string& description);
  void add_2d(const std::string& path, const std::vector<std::vector<double>>& rows,
              const std::string& units, const std::string& description);
  const Dataset* find(const std::string& path) const;
};

Status write_document(const std::string& path, const Document& doc);
Result<Document> read_document(const std::string& path);

// One group of the document as CSV: 1D datasets of equal length become columns; a 2D
// dataset [rows][cols] becomes long format (row, col, value). Fails if the group is empty or
// mixes incompatible shapes.
Status export_csv(const Document& doc, const std::string& group, std::ostream& out);

}  // namespace segscale::storage

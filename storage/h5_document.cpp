#include "storage/h5_document.h"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <ostream>
#include <set>

#include "storage/atomic_file.h"

namespace segscale::storage {
namespace {

std::mutex& h5_mutex() {
  static std::mutex m;
  return m;
}

void set_string_attr(hid_t obj, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);  // room for the terminator
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, type, value.empty() ? "" : value.c_str());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

std::string get_string_attr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return "";
  const hid_t attr = H5Aopen(obj, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(attr);
  const std::size_t n = H5Tget_size(type) + 1;
  std::string s(n, '\0');
  const hid_t mem = H5Tcopy(H5T_C_S1);
  H5Tset_size(mem, n);
  H5Aread(attr, mem, s.data());
  H5Tclose(mem);
  H5Tclose(type);
  H5Aclose(attr);
  s.resize(std::strlen(s.c_str()));
  return s;
}

struct Collect {
  std::vector<std::string> datasets;
};

herr_t attr_name(hid_t, const char* name, const H5A_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->push_back(name);
  return 0;
}

herr_t visit(hid_t, const char* name, const H5O_info_t* info, void* data) {
  if (info->type == H5O_TYPE_DATASET)
    static_cast<Collect*>(data)->datasets.push_back(std::string("/") + name);
  return 0;
}

}  // namespace

void Document::add(const std::string& path, std::vector<double> v, const std::string& units,
                   const std::string& description) {
  Dataset d{path, {v.size()}, std::move(v), units, description};
  datasets.push_back(std::move(d));
}

void Document::add_2d(const std::string& path, const std::vector<std::vector<double>>& rows,
                      const std::string& units, const std::string& description) {
  const std::size_t cols = rows.empty() ? 0 : rows.front().size();
  Dataset d{path, {rows.size(), cols}, {}, units, description};
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < cols; ++c) d.data.push_back(c < r.size() ? r[c] : NAN);
  }
  datasets.push_back(std::move(d));
}

const Dataset* Document::find(const std::string& path) const {
  for (const auto& d : datasets) {
    if (d.path == path) return &d;
  }
  return nullptr;
}

Status write_document(const std::string& path, const Document& doc) {
  const std::string tmp = temporary_name(path);
  {
    std::lock_guard lock(h5_mutex());
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as values, not stderr
    const hid_t file = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (file < 0) return Status(Code::kFailed, "cannot create HDF5 file '" + tmp + "'");
    for (const auto& [k, v] : doc.attributes) set_string_attr(file, k.c_str(), v);
    const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    bool ok = true;
    for (const auto& d : doc.datasets) {
      std::vector<hsize_t> dims(d.shape.begin(), d.shape.end());
      const hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
      const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
      if (d.data.size() >= 64) {
        std::vector<hsize_t> chunk(dims);
        // Chunks of whole rows, about 4096 values each.
        if (chunk.size() == 1)
          chunk[0] = std::min<hsize_t>(chunk[0], 4096);
        else
          chunk[0] = std::max<hsize_t>(
              1, std::min<hsize_t>(chunk[0], 4096 / std::max<hsize_t>(1, chunk[1])));
        H5Pset_chunk(dcpl, int(chunk.size()), chunk.data());
        H5Pset_deflate(dcpl, 4);
      }
      const hid_t ds =
          H5Dcreate2(file, d.path.c_str(), H5T_IEEE_F64LE, space, lcpl, dcpl, H5P_DEFAULT);
      ok = ok && ds >= 0 &&
           (d.data.empty() ||
            H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.data.data()) >= 0);
      if (ds >= 0) {
        set_string_attr(ds, "units", d.units);
        set_string_attr(ds, "description", d.description);
        H5Dclose(ds);
      }
      H5Pclose(dcpl);
      H5Sclose(space);
    }
    H5Pclose(lcpl);
    ok = H5Fclose(file) >= 0 && ok;
    if (!ok) {
      std::remove(tmp.c_str());
      return Status(Code::kFailed, "writing HDF5 file '" + tmp + "' failed");
    }
  }
  return commit_file(tmp, path);
}

Result<Document> read_document(const std::string& path) {
  std::lock_guard lock(h5_mutex());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return Status(Code::kNotFound, "cannot open HDF5 file '" + path + "'");
  Document doc;
  std::vector<std::string> names;
  hsize_t idx = 0;
  H5Aiterate2(file, H5_INDEX_NAME, H5_ITER_INC, &idx, attr_name, &names);
  for (const auto& n : names) doc.attributes[n] = get_string_attr(file, n.c_str());
  Collect c;
  H5Ovisit(file, H5_INDEX_NAME, H5_ITER_INC, visit, &c);
  for (const auto& p : c.datasets) {
    const hid_t ds = H5Dopen2(file, p.c_str(), H5P_DEFAULT);
    const hid_t space = H5Dget_space(ds);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    Dataset d;
    d.path = p;
    std::size_t n = 1;
    for (int r = 0; r < rank; ++r)
      d.shape.push_back(std::size_t(dims[r])), n *= std::size_t(dims[r]);
    d.data.resize(n);
    if (n) H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.data.data());
    d.units = get_string_attr(ds, "units");
    d.description = get_string_attr(ds, "description");
    H5Sclose(space);
    H5Dclose(ds);
    doc.datasets.push_back(std::move(d));
  }
  H5Fclose(file);
  return doc;
}

Status export_csv(const Document& doc, const std::string& group, std::ostream& out) {
  std::vector<const Dataset*> members;
  const std::string prefix = group.back() == '/' ? group : group + "/";
  for (const auto& d : doc.datasets) {
    if (d.path.rfind(prefix, 0) == 0 && d.path.find('/', prefix.size()) == std::string::npos)
      members.push_back(&d);
  }
  if (members.empty()) return Status(Code::kNotFound, "no datasets in group '" + group + "'");
  auto name = [&](const Dataset* d) { return d->path.substr(prefix.size()); };
  out.precision(17);
  if (members.size() == 1 && members[0]->shape.size() == 2) {
    const auto* d = members[0];
    out << "row,col," << name(d) << "\n";
    for (std::size_t r = 0; r < d->shape[0]; ++r) {
      for (std::size_t c = 0; c < d->shape[1]; ++c)
        out << r << "," << c << "," << d->data[r * d->shape[1] + c] << "\n";
    }
    return Status::ok();
  }
  // Columns: the 1D datasets sharing the most common length (others are listed as skipped).
  std::map<std::size_t, int> lengths;
  for (const auto* d : members) {
    if (d->shape.size() == 1) ++lengths[d->shape[0]];
  }
  if (lengths.empty())
    return Status(Code::kInvalidArgument,
                  "group '" + group + "' has several 2D datasets: export them one by one");
  const std::size_t n = std::max_element(lengths.begin(), lengths.end(), [](auto a, auto b) {
                          return a.second < b.second;
                        })->first;
  std::vector<const Dataset*> cols;
  for (const auto* d : members) {
    if (d->shape.size() == 1 && d->shape[0] == n) cols.push_back(d);
  }
  for (std::size_t c = 0; c < cols.size(); ++c)
    out << (c ? "," : "") << name(cols[c])
        << (cols[c]->units.empty() ? "" : " [" + cols[c]->units + "]");
  out << "\n";
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      out << (c ? "," : "");
      if (std::isfinite(cols[c]->data[r])) out << cols[c]->data[r];
    }
    out << "\n";
  }
  return Status::ok();
}

}  // namespace segscale::storage

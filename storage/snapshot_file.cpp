#include "storage/snapshot_file.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "storage/atomic_file.h"

namespace segscale::storage {
namespace {

// 02: the rebuild test's layer drifts and the sub-stepped intruder's partner forces joined
// the state.
constexpr char kMagic[8] = {'S', 'G', 'S', 'N', 'A', 'P', '0', '2'};

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    buf_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T, class A>
  void vec(const std::vector<T, A>& v) {
    pod<std::uint64_t>(v.size());
    // An empty vector's data() may be null, which memcpy and append must never see.
    if (!v.empty()) buf_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    buf_ += s;
  }
  const std::string& bytes() const { return buf_; }

 private:
  std::string buf_;
};

class Reader {
 public:
  explicit Reader(const std::string& b) : b_(b) {}
  template <class T>
  void pod(T& v) {
    need(sizeof v);
    std::memcpy(&v, b_.data() + pos_, sizeof v);
    pos_ += sizeof v;
  }
  template <class T, class A>
  void vec(std::vector<T, A>& v) {
    std::uint64_t n = 0;
    pod(n);
    need(n * sizeof(T));
    v.resize(n);
    if (n) std::memcpy(v.data(), b_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  void str(std::string& s) {
    std::uint64_t n = 0;
    pod(n);
    need(n);
    s.assign(b_.data() + pos_, n);
    pos_ += n;
  }
  bool ok() const { return ok_; }

 private:
  void need(std::size_t n) {
    if (pos_ + n > b_.size()) {
      ok_ = false;
      throw std::runtime_error("truncated");
    }
  }
  const std::string& b_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

// One function describes the layout for both directions.
template <class IO>
void layout(IO& io, dem::ShearCellState& s) {
  auto& p = s.system.p;
  for (auto* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz,
                  &p.tx, &p.ty, &p.tz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia}) {
    io.vec(*v);
  }
  io.vec(p.role);
  io.vec(p.species);
  auto& nl = s.system.list;
  io.vec(nl.start), io.vec(nl.partner), io.vec(nl.hx), io.vec(nl.hy), io.vec(nl.hz);
  io.vec(s.system.ref_x), io.vec(s.system.ref_y), io.vec(s.system.ref_z);
  io.vec(s.system.drift_u_m), io.vec(s.system.drift_du_m);
  io.vec(s.system.mts_partner), io.vec(s.system.mts_force);
  io.pod(s.system.lid);
  io.pod(s.system.drag_tau_s), io.pod(s.system.step), io.pod(s.system.rebuilds);
  io.pod(s.system.skin_m), io.pod(s.system.r_cell_m);
  auto& o = s.outputs;
  io.pod(o.bin_width_m), io.pod(o.bins), io.pod(o.area_m2);
  io.vec(o.intruder);
  std::uint64_t ns = o.samples.size();
  io.pod(ns);
  o.samples.resize(ns);
  for (auto& smp : o.samples) {
    io.pod(smp.t_s), io.pod(smp.lid_z_m);
    io.vec(smp.count), io.vec(smp.sum_vx), io.vec(smp.volume_m3), io.vec(smp.volume_small_m3);
    io.vec(smp.plane_fx_n), io.vec(smp.plane_fz_n);
  }
  io.pod(o.settle_s), io.pod(o.settle_mean_speed_mps), io.pod(o.rebuilds);
  io.pod(s.phase), io.pod(s.phase_step);
}

}  // namespace

Status write_snapshot(const std::string& path, const dem::ShearCellState& state,
                      const std::string& tag) {
  Writer w;
  w.str(tag);
  auto copy = state;  // layout() takes a mutable reference for the shared reader/writer path
  layout(w, copy);
  const std::string tmp = temporary_name(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(kMagic, sizeof kMagic);
    const std::uint64_t n = w.bytes().size(), h = fnv1a(w.bytes());
    out.write(reinterpret_cast<const char*>(&n), sizeof n);
    out.write(reinterpret_cast<const char*>(&h), sizeof h);
    out.write(w.bytes().data(), std::streamsize(n));
    if (!out.flush()) return Status(Code::kFailed, "cannot write snapshot '" + tmp + "'");
  }
  return commit_file(tmp, path);
}

Result<dem::ShearCellState> read_snapshot(const std::string& path, const std::string& tag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(Code::kNotFound, "no snapshot at '" + path + "'");
  char magic[8];
  std::uint64_t n = 0, h = 0;
  in.read(magic, sizeof magic);
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  in.read(reinterpret_cast<char*>(&h), sizeof h);
  if (in && std::memcmp(magic, kMagic, 6) == 0 && std::memcmp(magic, kMagic, 8) != 0) {
    return Status(Code::kFailed, "snapshot '" + path + "' has format " + std::string(magic + 6, 2) +
                                     ", this segscale reads " + std::string(kMagic + 6, 2) +
                                     "; start the run afresh");
  }
  if (!in || std::memcmp(magic, kMagic, sizeof magic) != 0 || n > (std::uint64_t(1) << 36)) {
    return Status(Code::kFailed, "'" + path + "' is not a segscale snapshot");
  }
  std::string payload(n, '\0');
  in.read(payload.data(), std::streamsize(n));
  if (!in || fnv1a(payload) != h) {
    return Status(Code::kFailed, "snapshot '" + path + "' is damaged (checksum mismatch)");
  }
  dem::ShearCellState s;
  try {
    Reader r(payload);
    std::string stored;
    r.str(stored);
    if (stored != tag) {
      return Status(Code::kFailed, "snapshot '" + path + "' belongs to another scene");
    }
    layout(r, s);
  } catch (const std::exception&) {
    return Status(Code::kFailed, "snapshot '" + path + "' is truncated");
  }
  return s;
}

}  // namespace segscale::storage

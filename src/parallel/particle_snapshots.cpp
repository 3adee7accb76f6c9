#include "parallel/particle_snapshots.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <stdexcept>
#include <utility>

#include "parallel/h5_handle.hpp"

namespace dem {
namespace {

constexpr const char* kFormat = "subsoil-dem particles 1";

struct Entry {
  std::string name;  // 6-digit index
  double time = 0.0;
  std::int64_t step = 0;
  std::string label, stage;
  std::uint64_t balls = 0, bonds = 0;
};

// Creation property list (group or dataset) with object time stamps off: equal data give equal bytes.
h5::PropList untimed(hid_t cls, const std::string& what) {
  auto p = h5::make<h5::PropList>(H5Pcreate(cls), what);
  h5::check(H5Pset_obj_track_times(p.get(), false), what);
  return p;
}

h5::Datatype string_type(std::size_t len, const std::string& what) {
  auto type = h5::make<h5::Datatype>(H5Tcopy(H5T_C_S1), what);
  h5::check(H5Tset_size(type.get(), std::max<std::size_t>(len, 1)), what);
  h5::check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), what);
  h5::check(H5Tset_cset(type.get(), H5T_CSET_UTF8), what);
  return type;
}

void write_string_attribute(hid_t obj, const std::string& name, const std::string& value, const std::string& what) {
  auto type = string_type(value.size(), what);
  auto space = h5::make<h5::Dataspace>(H5Screate(H5S_SCALAR), what);
  auto attr = h5::make<h5::Attribute>(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), what);
  h5::check(H5Awrite(attr.get(), type.get(), value.c_str()), what);
}

template <class T>
void write_scalar_attribute(hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type, T value, const std::string& what) {
  auto space = h5::make<h5::Dataspace>(H5Screate(H5S_SCALAR), what);
  auto attr = h5::make<h5::Attribute>(H5Acreate2(obj, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), what);
  h5::check(H5Awrite(attr.get(), mem_type, &value), what);
}

// A scalar fixed-length string dataset (contiguous: a deck can exceed the 64 KiB attribute limit).
void write_string_dataset(hid_t loc, const char* name, const std::string& value, const std::string& what) {
  auto type = string_type(value.size(), what);
  auto space = h5::make<h5::Dataspace>(H5Screate(H5S_SCALAR), what);
  auto dcpl = untimed(H5P_DATASET_CREATE, what);
  auto ds = h5::make<h5::Dataset>(H5Dcreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), what);
  h5::check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, value.c_str()), what);
}

// A fixed-length string (what this file writes) from an attribute or a dataset.
std::string read_fixed_string(hid_t type, const std::string& what, auto read) {
  if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) != 0) throw std::runtime_error(what + ": not a fixed-length string");
  std::string buf(H5Tget_size(type), '\0');
  h5::check(read(type, buf.data()), what);
  buf.erase(buf.find_last_not_of('\0') + 1);
  return buf;
}

std::string read_string_attribute(hid_t obj, const std::string& name, const std::string& what) {
  auto attr = h5::make<h5::Attribute>(H5Aopen(obj, name.c_str(), H5P_DEFAULT), what);
  auto type = h5::make<h5::Datatype>(H5Aget_type(attr.get()), what);
  return read_fixed_string(type.get(), what, [&](hid_t t, void* b) { return H5Aread(attr.get(), t, b); });
}

template <class T>
T read_scalar_attribute(hid_t obj, const std::string& name, hid_t mem_type, const std::string& what) {
  auto attr = h5::make<h5::Attribute>(H5Aopen(obj, name.c_str(), H5P_DEFAULT), what);
  T v{};
  h5::check(H5Aread(attr.get(), mem_type, &v), what);
  return v;
}

std::uint64_t rows_of(hid_t group, const char* name, const std::string& what) {
  auto ds = h5::make<h5::Dataset>(H5Dopen2(group, name, H5P_DEFAULT), what);
  auto space = h5::make<h5::Dataspace>(H5Dget_space(ds.get()), what);
  hsize_t dims[2] = {0, 0};
  h5::check(H5Sget_simple_extent_dims(space.get(), dims, nullptr), what);
  return dims[0];
}

// One contiguous dataset of rows x cols (cols 0 = 1-D), with its units.
void write_array(hid_t group, const char* name, hid_t file_type, hid_t mem_type, std::size_t rows, int cols, const void* data,
                 const char* units, const std::string& where) {
  const std::string what = where + ": cannot write " + name;
  const hsize_t dims[2] = {rows, static_cast<hsize_t>(cols)};
  auto space = h5::make<h5::Dataspace>(H5Screate_simple(cols > 0 ? 2 : 1, dims, nullptr), what);
  auto dcpl = untimed(H5P_DATASET_CREATE, what);
  auto ds = h5::make<h5::Dataset>(H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), what);
  if (rows > 0) h5::check(H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), what);
  write_string_attribute(ds.get(), "units", units, what);
}

// File access without HDF5's file lock: a reader that holds the file open (ParaView, h5py) between two snapshots
// must not make the next append fail and end the run. The file is consistent whenever it is closed.
h5::PropList unlocked_access(const std::string& what) {
  auto fapl = h5::make<h5::PropList>(H5Pcreate(H5P_FILE_ACCESS), what);
  h5::check(H5Pset_file_locking(fapl.get(), false, true), what);
  return fapl;
}

std::string g17(double v) { return fmt::format("{:.17g}", v); }

// The XDMF 3 sidecar text for the given snapshots of the HDF5 file named h5_name (relative to the sidecar).
std::string xdmf_text(const std::string& h5_name, const std::vector<Entry>& entries) {
  std::string s;
  s += "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n";
  s += "  <Grid Name=\"snapshots\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const Entry& e : entries) {
    const std::string at = h5_name + ":/snapshots/" + e.name + "/";
    auto item = [&](const std::string& dims, const char* type, int precision, const char* ds) {
      return fmt::format("<DataItem Dimensions=\"{}\" NumberType=\"{}\" Precision=\"{}\" Format=\"HDF\">{}{}</DataItem>", dims,
                         type, precision, at, ds);
    };
    const std::string n = std::to_string(e.balls), m = std::to_string(e.bonds);
    const std::string geometry = "     <Geometry GeometryType=\"XYZ\">" + item(n + " 3", "Float", 8, "position") + "</Geometry>\n";
    auto attribute = [&](const char* name, const char* kind, const char* center, const std::string& dims, const char* type) {
      return fmt::format("     <Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"{}\">{}</Attribute>\n", name, kind, center,
                         item(dims, type, 8, name));
    };
    s += fmt::format("   <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n", e.name);
    s += fmt::format("    <Time Value=\"{}\"/>\n", g17(e.time));
    s += "    <Grid Name=\"balls\" GridType=\"Uniform\">\n";
    s += fmt::format("     <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" NodesPerElement=\"1\"/>\n", n);
    s += geometry;
    s += attribute("radius", "Scalar", "Node", n, "Float");
    s += attribute("gid", "Scalar", "Node", n, "Int");  // read as int64: legacy readers lack unsigned 64-bit
    s += attribute("velocity", "Vector", "Node", n + " 3", "Float");
    s += attribute("spin", "Vector", "Node", n + " 3", "Float");
    s += "    </Grid>\n";
    if (e.bonds > 0) {
      s += "    <Grid Name=\"bonds\" GridType=\"Uniform\">\n";
      s += fmt::format("     <Topology TopologyType=\"Polyline\" NumberOfElements=\"{}\" NodesPerElement=\"2\">{}</Topology>\n", m,
                       item(m + " 2", "Int", 8, "bond_rows"));
      s += geometry;
      s += attribute("bond_normal_force", "Scalar", "Cell", m, "Float");
      s += "    </Grid>\n";
    }
    s += "   </Grid>\n";
  }
  s += "  </Grid>\n </Domain>\n</Xdmf>\n";
  return s;
}

}  // namespace

std::string xdmf_sidecar_path(const std::string& h5_path) {
  std::filesystem::path p(h5_path);
  if (p.extension() == ".h5" || p.extension() == ".hdf5") p.replace_extension();
  return p.string() + ".xmf";
}

struct ParticleSnapshotFile::Impl {
  std::string path;
  std::vector<Entry> entries;

  std::string where() const { return "particle snapshot file '" + path + "'"; }

  // Written to a temporary name and renamed over the old sidecar: readers see the old or the new one.
  void write_sidecar() const {
    const std::string target = xdmf_sidecar_path(path);
    const std::string tmp = target + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << xdmf_text(std::filesystem::path(path).filename().string(), entries);
      out.flush();
      if (!out) throw std::runtime_error("cannot write the XDMF sidecar '" + tmp + "'");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, target, ec);
    if (ec) throw std::runtime_error("cannot rename '" + tmp + "' to '" + target + "': " + ec.message());
  }

  h5::File open_rw() const {
    const std::string what = "cannot open " + where() + " for writing";
    auto fapl = unlocked_access(what);
    return h5::make<h5::File>(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()), what);
  }

  static void close(h5::File& f, const std::string& what) {
    if (f.close() < 0) h5::fail("cannot close " + what);
  }
};

ParticleSnapshotFile::ParticleSnapshotFile(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
ParticleSnapshotFile::~ParticleSnapshotFile() = default;
ParticleSnapshotFile::ParticleSnapshotFile(ParticleSnapshotFile&&) noexcept = default;
ParticleSnapshotFile& ParticleSnapshotFile::operator=(ParticleSnapshotFile&&) noexcept = default;

std::size_t ParticleSnapshotFile::count() const { return impl_ ? impl_->entries.size() : 0; }
const std::string& ParticleSnapshotFile::path() const { return impl_->path; }

ParticleSnapshotFile ParticleSnapshotFile::create(const std::string& path, const std::string& deck_text, const std::string& resolved_deck,
                                                  const std::string& code_version) {
  h5::ScopedErrorSilence silence;
  auto d = std::make_unique<Impl>();
  d->path = path;
  const std::string where = d->where();
  auto fapl = unlocked_access("cannot create " + where);
  auto file = h5::make<h5::File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), "cannot create " + where);
  write_string_attribute(file.get(), "format", kFormat, where);
  write_string_attribute(file.get(), "code_version", code_version, where);
  {
    auto gcpl = untimed(H5P_GROUP_CREATE, where);
    auto run = h5::make<h5::Group>(H5Gcreate2(file.get(), "run", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), where + ": cannot create /run");
    write_string_dataset(run.get(), "deck", deck_text, where + ": cannot write /run/deck");
    write_string_dataset(run.get(), "resolved_deck", resolved_deck, where + ": cannot write /run/resolved_deck");
    auto snaps = h5::make<h5::Group>(H5Gcreate2(file.get(), "snapshots", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT),
                                     where + ": cannot create /snapshots");
  }
  Impl::close(file, where);
  d->write_sidecar();
  return ParticleSnapshotFile(std::move(d));
}

ParticleSnapshotFile ParticleSnapshotFile::reopen(const std::string& path, const std::string& deck_text, const std::string& resolved_deck,
                                                  std::int64_t keep_step) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return create(path, deck_text, resolved_deck, DEM_VERSION);
  h5::ScopedErrorSilence silence;
  auto d = std::make_unique<Impl>();
  d->path = path;
  const std::string where = d->where();
  auto file = d->open_rw();
  if (H5Lexists(file.get(), "run", H5P_DEFAULT) <= 0 || H5Lexists(file.get(), "run/deck", H5P_DEFAULT) <= 0 ||
      H5Lexists(file.get(), "snapshots", H5P_DEFAULT) <= 0)
    throw std::runtime_error(where + " has no /run/deck or /snapshots: not a particle snapshot file");
  {
    const std::string what = where + ": cannot read /run/deck";
    auto ds = h5::make<h5::Dataset>(H5Dopen2(file.get(), "run/deck", H5P_DEFAULT), what);
    auto type = h5::make<h5::Datatype>(H5Dget_type(ds.get()), what);
    const std::string stored = read_fixed_string(type.get(), what, [&](hid_t t, void* b) {
      return H5Dread(ds.get(), t, H5S_ALL, H5S_ALL, H5P_DEFAULT, b);
    });
    if (stored != deck_text) throw std::runtime_error(where + " was written for another deck: refusing to continue it");
  }
  auto snaps = h5::make<h5::Group>(H5Gopen2(file.get(), "snapshots", H5P_DEFAULT), where + ": cannot open /snapshots");
  H5G_info_t info;
  h5::check(H5Gget_info(snaps.get(), &info), where + ": cannot list /snapshots");
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t len = h5::check(H5Lget_name_by_idx(snaps.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT), where);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    h5::check(H5Lget_name_by_idx(snaps.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(), H5P_DEFAULT), where);
    name.resize(static_cast<std::size_t>(len));
    names.push_back(name);
  }
  for (const std::string& name : names) {  // 6-digit names: name order is time order
    const std::string what = where + ": snapshot " + name;
    Entry e;
    bool complete = true;
    try {
      auto g = h5::make<h5::Group>(H5Gopen2(snaps.get(), name.c_str(), H5P_DEFAULT), what);
      e.name = name;
      e.time = read_scalar_attribute<double>(g.get(), "time", H5T_NATIVE_DOUBLE, what);
      e.step = read_scalar_attribute<std::int64_t>(g.get(), "step", H5T_NATIVE_INT64, what);
      e.label = read_string_attribute(g.get(), "label", what);
      e.stage = read_string_attribute(g.get(), "stage", what);
      e.balls = rows_of(g.get(), "gid", what);
      e.bonds = rows_of(g.get(), "bonds", what);
      complete = H5Lexists(g.get(), "contact_bonds", H5P_DEFAULT) > 0;  // the last dataset append() writes
    } catch (const std::runtime_error&) {
      if (name != names.back()) throw;
      complete = false;
    }
    if (!complete && name != names.back()) throw std::runtime_error(what + " is incomplete");
    if (!complete || e.step > keep_step) {  // a snapshot past the checkpoint, or the one a crash cut short
      h5::check(H5Ldelete(snaps.get(), name.c_str(), H5P_DEFAULT), what + ": cannot remove it");
      continue;
    }
    if (name != fmt::format("{:06d}", d->entries.size())) throw std::runtime_error(what + ": snapshots are not numbered 0, 1, 2, ...");
    d->entries.push_back(std::move(e));
  }
  h5::check(H5Fflush(file.get(), H5F_SCOPE_LOCAL), "cannot flush " + where);
  snaps.reset();
  Impl::close(file, where);
  d->write_sidecar();
  return ParticleSnapshotFile(std::move(d));
}

bool ParticleSnapshotFile::append(const Snapshot& s, const std::string& label, const std::string& stage) {
  Impl& d = *impl_;
  if (!d.entries.empty()) {
    const Entry& last = d.entries.back();
    // Nothing has changed since a snapshot of the same step, except at a stage start (bonds installed,
    // balls removed); a restart that enters the same stage again finds its stage_start already there.
    const bool end = label == "stage_end" || label == "run_end";
    if (last.step == s.counters.steps && (end || (last.label == label && last.stage == stage))) return false;
  }
  Entry e{fmt::format("{:06d}", d.entries.size()), s.time, s.counters.steps, label, stage, s.particles.size(), s.bond_keys.size()};
  const std::string where = d.where() + ", snapshot " + e.name;

  const std::size_t n = s.particles.size(), m = s.bond_keys.size();
  std::vector<std::uint64_t> gid(n);
  std::vector<double> x(3 * n), v(3 * n), w(3 * n), radius(n), mass(n);
  auto put3 = [](std::vector<double>& a, std::size_t i, const Vec3& u) { a[3 * i] = u.x; a[3 * i + 1] = u.y; a[3 * i + 2] = u.z; };
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleRecord& p = s.particles[i];
    gid[i] = p.gid;
    put3(x, i, p.x);
    put3(v, i, p.v);
    put3(w, i, p.w);
    radius[i] = p.radius;
    mass[i] = p.mass;
  }
  auto row_of = [&](GlobalId g) {
    const auto it = std::lower_bound(gid.begin(), gid.end(), g);
    if (it == gid.end() || *it != g) throw std::runtime_error(where + ": a bond names ball " + std::to_string(g) + ", which is not in the snapshot");
    return static_cast<std::int64_t>(it - gid.begin());
  };
  std::vector<std::uint64_t> bonds(2 * m);
  std::vector<std::int64_t> rows(2 * m);
  std::vector<double> fn(m);
  for (std::size_t k = 0; k < m; ++k) {
    bonds[2 * k] = s.bond_keys[k].lo;
    bonds[2 * k + 1] = s.bond_keys[k].hi;
    rows[2 * k] = row_of(s.bond_keys[k].lo);
    rows[2 * k + 1] = row_of(s.bond_keys[k].hi);
    fn[k] = s.bonds[k].normal_force;
  }
  std::vector<std::uint64_t> contact_bonds;
  for (std::size_t k = 0; k < s.contact_keys.size(); ++k)
    if (s.contacts[k].flags & kContactBonded) contact_bonds.insert(contact_bonds.end(), {s.contact_keys[k].lo, s.contact_keys[k].hi});

  h5::ScopedErrorSilence silence;
  auto file = d.open_rw();
  {
    const std::string path_in_file = "snapshots/" + e.name;
    auto gcpl = untimed(H5P_GROUP_CREATE, where);
    auto g = h5::make<h5::Group>(H5Gcreate2(file.get(), path_in_file.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT),
                                 "cannot create " + where);
    try {
      write_scalar_attribute(g.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s.time, where);
      write_scalar_attribute(g.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, static_cast<std::int64_t>(s.counters.steps), where);
      write_string_attribute(g.get(), "label", label, where);
      write_string_attribute(g.get(), "stage", stage, where);
      const hid_t f64 = H5T_IEEE_F64LE, u64 = H5T_STD_U64LE, md = H5T_NATIVE_DOUBLE, mu = H5T_NATIVE_UINT64;
      write_array(g.get(), "gid", u64, mu, n, 0, gid.data(), "1", where);
      write_array(g.get(), "position", f64, md, n, 3, x.data(), "m", where);
      write_array(g.get(), "velocity", f64, md, n, 3, v.data(), "m/s", where);
      write_array(g.get(), "spin", f64, md, n, 3, w.data(), "rad/s", where);
      write_array(g.get(), "radius", f64, md, n, 0, radius.data(), "m", where);
      write_array(g.get(), "mass", f64, md, n, 0, mass.data(), "kg", where);
      write_array(g.get(), "bonds", u64, mu, m, 2, bonds.data(), "1", where);
      write_array(g.get(), "bond_rows", H5T_STD_I64LE, H5T_NATIVE_INT64, m, 2, rows.data(), "1", where);
      write_array(g.get(), "bond_normal_force", f64, md, m, 0, fn.data(), "N", where);
      write_array(g.get(), "contact_bonds", u64, mu, contact_bonds.size() / 2, 2, contact_bonds.data(), "1", where);
    } catch (...) {
      g.reset();
      H5Ldelete(file.get(), path_in_file.c_str(), H5P_DEFAULT);  // best effort: no half-written snapshot stays listed
      throw;
    }
  }
  h5::check(H5Fflush(file.get(), H5F_SCOPE_LOCAL), "cannot flush " + where);
  Impl::close(file, where);
  d.entries.push_back(std::move(e));
  d.write_sidecar();
  return true;
}

}  // namespace dem

#include "parallel/timeseries.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <utility>

#include "parallel/h5_handle.hpp"

namespace dem {

namespace {

constexpr hsize_t kChunkRows = 1024;  // 8 KiB chunks of doubles
constexpr const char* kFormat = "subsoil-dem timeseries 1";
constexpr const char* kTimeName = "time";
constexpr double kRelTol = 1e-12;  // t_keep comparison

std::string fmt_double(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Fixed-length UTF-8 string type of len bytes (at least 1: HDF5 has no zero-size strings; an empty
// string is stored as one NUL, which NULLPAD readers, h5py included, return as "").
h5::Datatype string_type(std::size_t len) {
  auto type = h5::make<h5::Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy(H5T_C_S1)");
  h5::check(H5Tset_size(type.get(), std::max<std::size_t>(len, 1)), "H5Tset_size");
  h5::check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "H5Tset_strpad");
  h5::check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset");
  return type;
}

void write_string_attribute(hid_t obj, const std::string& name, const std::string& value,
                            const std::string& where) {
  const std::string what = where + ": cannot write attribute '" + name + "'";
  auto type = string_type(value.size());
  auto space = h5::make<h5::Dataspace>(H5Screate(H5S_SCALAR), what);
  auto attr = h5::make<h5::Attribute>(
      H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), what);
  // c_str() always has at least max(size, 1) readable bytes.
  h5::check(H5Awrite(attr.get(), type.get(), value.c_str()), what);
}

// Reads a one-element string (fixed or variable length) through read(memtype, buffer).
template <class Read>
std::string read_string(hid_t file_type, hid_t space, Read read, const std::string& what) {
  if (H5Tget_class(file_type) != H5T_STRING) throw std::runtime_error(what + ": not a string");
  if (h5::check(H5Sget_simple_extent_npoints(space), what) != 1)
    throw std::runtime_error(what + ": not a single string");
  const htri_t is_vlen = h5::check(H5Tis_variable_str(file_type), what);
  if (is_vlen > 0) {
    auto mem = h5::make<h5::Datatype>(H5Tcopy(H5T_C_S1), what);
    h5::check(H5Tset_size(mem.get(), H5T_VARIABLE), what);
    h5::check(H5Tset_cset(mem.get(), H5Tget_cset(file_type)), what);
    char* ptr = nullptr;
    h5::check(read(mem.get(), static_cast<void*>(&ptr)), what);
    std::string out = ptr ? ptr : "";
    H5free_memory(ptr);
    return out;
  }
  const std::size_t size = H5Tget_size(file_type);
  if (size == 0) h5::fail(what);
  auto mem = h5::make<h5::Datatype>(H5Tcopy(file_type), what);
  std::string buf(size, '\0');
  h5::check(read(mem.get(), static_cast<void*>(buf.data())), what);
  switch (H5Tget_strpad(file_type)) {
    case H5T_STR_NULLTERM: buf.resize(std::min(buf.find('\0'), buf.size())); break;
    case H5T_STR_SPACEPAD: buf.erase(buf.find_last_not_of(' ') + 1); break;
    default: buf.erase(buf.find_last_not_of('\0') + 1); break;  // NULLPAD
  }
  return buf;
}

std::string read_string_attribute(hid_t obj, const std::string& name, const std::string& what) {
  auto attr = h5::make<h5::Attribute>(H5Aopen(obj, name.c_str(), H5P_DEFAULT), what);
  auto type = h5::make<h5::Datatype>(H5Aget_type(attr.get()), what);
  auto space = h5::make<h5::Dataspace>(H5Aget_space(attr.get()), what);
  return read_string(
      type.get(), space.get(),
      [&](hid_t mem, void* buf) { return H5Aread(attr.get(), mem, buf); }, what);
}

std::string read_string_dataset(hid_t loc, const std::string& name, const std::string& what) {
  auto ds = h5::make<h5::Dataset>(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), what);
  auto type = h5::make<h5::Datatype>(H5Dget_type(ds.get()), what);
  auto space = h5::make<h5::Dataspace>(H5Dget_space(ds.get()), what);
  return read_string(
      type.get(), space.get(),
      [&](hid_t mem, void* buf) { return H5Dread(ds.get(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf); },
      what);
}

bool link_exists(hid_t loc, const char* name) {
  return H5Lexists(loc, name, H5P_DEFAULT) > 0;
}

// t is kept if t <= t_keep, or equal to it within kRelTol relative. NaN is never kept.
bool keep_time(double t, double t_keep) {
  if (t <= t_keep) return true;
  return std::abs(t - t_keep) <= kRelTol * std::max(std::abs(t), std::abs(t_keep));
}

void validate_name(const std::string& name) {
  if (name.empty()) throw std::invalid_argument("TimeSeriesFile::add_column: empty column name");
  if (name == kTimeName || name == ".")
    throw std::invalid_argument("TimeSeriesFile::add_column: column name '" + name +
                                "' is reserved");
  if (name.find('/') != std::string::npos)
    throw std::invalid_argument("TimeSeriesFile::add_column: column name '" + name +
                                "' contains '/'");
}

}  // namespace

struct TimeSeriesFile::Impl {
  struct Column {
    std::string name;
    std::string units;
    h5::Dataset ds;
  };

  // Declaration order matters: members are destroyed in reverse, so the file closes last.
  std::string path;
  h5::File file;
  h5::Group series;
  h5::Dataspace one;  // memory dataspace of one double, shared by every write
  Column time;
  std::vector<Column> columns;  // declared columns, in append order
  std::vector<Column> pending;  // columns of a reopened file not declared again yet
  std::size_t rows = 0;
  double last_time = 0.0;
  bool have_last = false;
  bool appended = false;  // append() has been called on this object

  std::string where() const { return "time-series file '" + path + "'"; }

  Column create_column(const std::string& name, const std::string& units) {
    const std::string what = where() + ": cannot create column '" + name + "'";
    const hsize_t dims = rows;  // back-filled with NaN on a reopened file with rows
    const hsize_t maxdims = H5S_UNLIMITED;
    auto space = h5::make<h5::Dataspace>(H5Screate_simple(1, &dims, &maxdims), what);
    auto dcpl = h5::make<h5::PropList>(H5Pcreate(H5P_DATASET_CREATE), what);
    h5::check(H5Pset_chunk(dcpl.get(), 1, &kChunkRows), what);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    h5::check(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_DOUBLE, &nan), what);
    Column col{name, units, {}};
    col.ds = h5::make<h5::Dataset>(H5Dcreate2(series.get(), name.c_str(), H5T_IEEE_F64LE,
                                              space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                                   what);
    write_string_attribute(col.ds.get(), "units", units, what);
    return col;
  }

  // Grows col to n rows and writes v into row n-1 (one-element hyperslab).
  void write_last(Column& col, hsize_t n, double v) {
    if (H5Dset_extent(col.ds.get(), &n) < 0)
      h5::fail(where() + ": cannot extend column '" + col.name + "'");
    h5::Dataspace fs(H5Dget_space(col.ds.get()));
    if (!fs) h5::fail(where() + ": H5Dget_space on column '" + col.name + "'");
    const hsize_t start = n - 1;
    const hsize_t count = 1;
    if (H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, &start, nullptr, &count, nullptr) < 0 ||
        H5Dwrite(col.ds.get(), H5T_NATIVE_DOUBLE, one.get(), fs.get(), H5P_DEFAULT, &v) < 0)
      h5::fail(where() + ": cannot write row " + std::to_string(start) + " of column '" +
               col.name + "'");
  }

  // Best effort (no throw): every dataset back to n rows.
  void cut_back(hsize_t n) noexcept {
    H5Dset_extent(time.ds.get(), &n);
    for (auto& c : columns) H5Dset_extent(c.ds.get(), &n);
  }
};

TimeSeriesFile::TimeSeriesFile(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
TimeSeriesFile::TimeSeriesFile(TimeSeriesFile&&) noexcept = default;
TimeSeriesFile& TimeSeriesFile::operator=(TimeSeriesFile&&) noexcept = default;

TimeSeriesFile::~TimeSeriesFile() {
  if (impl_) {
    h5::ScopedErrorSilence silence;
    impl_.reset();
  }
}

TimeSeriesFile::Impl& TimeSeriesFile::impl(const char* op) {
  if (!impl_) throw std::logic_error(std::string("TimeSeriesFile::") + op + " on a moved-from object");
  return *impl_;
}

TimeSeriesFile TimeSeriesFile::create(const std::string& path, const std::string& deck_text,
                                      const std::string& code_version) {
  h5::ScopedErrorSilence silence;
  auto d = std::make_unique<Impl>();
  d->path = path;
  const std::string where = d->where();

  d->file = h5::make<h5::File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                               "cannot create " + where);
  write_string_attribute(d->file.get(), "format", kFormat, where);

  {
    const std::string what = where + ": cannot create /run";
    auto run = h5::make<h5::Group>(
        H5Gcreate2(d->file.get(), "run", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), what);
    write_string_attribute(run.get(), "code_version", code_version, where);
    write_string_attribute(run.get(), "created", utc_now(), where);
    // The deck can be long: a dataset (contiguous) rather than an attribute (64 KiB limit).
    const std::string deck_what = where + ": cannot write /run/deck";
    auto type = string_type(deck_text.size());
    auto space = h5::make<h5::Dataspace>(H5Screate(H5S_SCALAR), deck_what);
    auto deck = h5::make<h5::Dataset>(H5Dcreate2(run.get(), "deck", type.get(), space.get(),
                                                 H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                                      deck_what);
    h5::check(H5Dwrite(deck.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, deck_text.c_str()),
              deck_what);
  }

  {
    // Track link creation order so readers (h5py) list the columns in declaration order.
    const std::string what = where + ": cannot create /timeseries";
    auto gcpl = h5::make<h5::PropList>(H5Pcreate(H5P_GROUP_CREATE), what);
    h5::check(H5Pset_link_creation_order(gcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
              what);
    d->series = h5::make<h5::Group>(
        H5Gcreate2(d->file.get(), "timeseries", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), what);
  }

  const hsize_t one = 1;
  d->one = h5::make<h5::Dataspace>(H5Screate_simple(1, &one, nullptr), where);
  d->time = d->create_column(kTimeName, "s");
  h5::check(H5Fflush(d->file.get(), H5F_SCOPE_LOCAL), "cannot flush " + where);
  return TimeSeriesFile(std::move(d));
}

TimeSeriesFile TimeSeriesFile::reopen(const std::string& path, const std::string& deck_text,
                                      double t_keep) {
  h5::ScopedErrorSilence silence;
  auto d = std::make_unique<Impl>();
  d->path = path;
  const std::string where = d->where();

  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw std::runtime_error(where + " does not exist: cannot continue the restarted run's time series");
  const htri_t is_h5 = H5Fis_hdf5(path.c_str());
  if (is_h5 < 0) h5::fail(where + " is not readable");
  if (is_h5 == 0) throw std::runtime_error(where + " is not an HDF5 file");
  d->file = h5::make<h5::File>(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT),
                               "cannot open " + where + " for writing");

  if (!link_exists(d->file.get(), "run") || !link_exists(d->file.get(), "run/deck") ||
      !link_exists(d->file.get(), "timeseries"))
    throw std::runtime_error(where + " has no /run/deck or /timeseries: not a subsoil-dem time-series file");
  const std::string stored = read_string_dataset(d->file.get(), "run/deck", where + ": cannot read /run/deck");
  if (stored != deck_text) {
    const auto diff = std::mismatch(stored.begin(), stored.end(), deck_text.begin(), deck_text.end());
    throw std::runtime_error(
        where + ": the deck text differs from the one the file was written with (stored " +
        std::to_string(stored.size()) + " bytes, given " + std::to_string(deck_text.size()) +
        " bytes, first difference at byte " + std::to_string(diff.first - stored.begin()) +
        "); refusing to continue a different run's time series");
  }

  d->series = h5::make<h5::Group>(H5Gopen2(d->file.get(), "timeseries", H5P_DEFAULT),
                                  where + ": cannot open /timeseries");
  const hsize_t one = 1;
  d->one = h5::make<h5::Dataspace>(H5Screate_simple(1, &one, nullptr), where);

  // List the columns, in creation order where the group tracks it.
  H5_index_t index = H5_INDEX_NAME;
  {
    auto gcpl = h5::make<h5::PropList>(H5Gget_create_plist(d->series.get()), where);
    unsigned flags = 0;
    h5::check(H5Pget_link_creation_order(gcpl.get(), &flags), where);
    if (flags & H5P_CRT_ORDER_INDEXED) index = H5_INDEX_CRT_ORDER;
  }
  H5G_info_t info;
  h5::check(H5Gget_info(d->series.get(), &info), where + ": cannot list /timeseries");
  bool have_time = false;
  hsize_t common = std::numeric_limits<hsize_t>::max();
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const std::string what = where + ": cannot read /timeseries";
    const ssize_t len =
        h5::check(H5Lget_name_by_idx(d->series.get(), ".", index, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT), what);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    h5::check(H5Lget_name_by_idx(d->series.get(), ".", index, H5_ITER_INC, i, name.data(), name.size(), H5P_DEFAULT),
              what);
    name.resize(static_cast<std::size_t>(len));

    const std::string col_what = where + ": column /timeseries/" + name;
    h5::Object obj = h5::make<h5::Object>(H5Oopen(d->series.get(), name.c_str(), H5P_DEFAULT), col_what);
    if (H5Iget_type(obj.get()) != H5I_DATASET)
      throw std::runtime_error(col_what + " is not a dataset");
    Impl::Column col{name, "", h5::Dataset(obj.release())};
    {
      auto type = h5::make<h5::Datatype>(H5Dget_type(col.ds.get()), col_what);
      auto space = h5::make<h5::Dataspace>(H5Dget_space(col.ds.get()), col_what);
      if (H5Tget_class(type.get()) != H5T_FLOAT || H5Tget_size(type.get()) != sizeof(double) ||
          H5Sget_simple_extent_ndims(space.get()) != 1)
        throw std::runtime_error(col_what + " is not a 1-D dataset of doubles");
      hsize_t extent = 0;
      h5::check(H5Sget_simple_extent_dims(space.get(), &extent, nullptr), col_what);
      common = std::min(common, extent);
    }
    if (h5::check(H5Aexists(col.ds.get(), "units"), col_what) > 0)
      col.units = read_string_attribute(col.ds.get(), "units", col_what + ": cannot read units");
    if (name == kTimeName) {
      have_time = true;
      d->time = std::move(col);
    } else {
      d->pending.push_back(std::move(col));
    }
  }
  if (!have_time) throw std::runtime_error(where + " has no /timeseries/time");

  // Rows to keep: the leading rows with time <= t_keep (the series is increasing in time).
  std::vector<double> times(common);
  if (common > 0) {
    const std::string what = where + ": cannot read /timeseries/time";
    auto mem = h5::make<h5::Dataspace>(H5Screate_simple(1, &common, nullptr), what);
    auto fs = h5::make<h5::Dataspace>(H5Dget_space(d->time.ds.get()), what);
    const hsize_t start = 0;
    h5::check(H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, &start, nullptr, &common, nullptr), what);
    h5::check(H5Dread(d->time.ds.get(), H5T_NATIVE_DOUBLE, mem.get(), fs.get(), H5P_DEFAULT, times.data()),
              what);
  }
  const auto first_removed =
      std::find_if(times.begin(), times.end(), [&](double t) { return !keep_time(t, t_keep); });
  hsize_t keep = static_cast<hsize_t>(first_removed - times.begin());

  auto shrink = [&](Impl::Column& col) {
    h5::check(H5Dset_extent(col.ds.get(), &keep), where + ": cannot shrink column '" + col.name + "'");
  };
  shrink(d->time);
  for (auto& col : d->pending) shrink(col);
  h5::check(H5Fflush(d->file.get(), H5F_SCOPE_LOCAL), "cannot flush " + where);

  d->rows = keep;
  d->have_last = keep > 0;
  if (d->have_last) d->last_time = times[keep - 1];
  return TimeSeriesFile(std::move(d));
}

void TimeSeriesFile::add_column(const std::string& name, const std::string& units) {
  Impl& d = impl("add_column");
  if (d.appended)
    throw std::logic_error("TimeSeriesFile::add_column('" + name + "'): columns must be declared before the first append");
  validate_name(name);
  const auto same = [&](const Impl::Column& c) { return c.name == name; };
  if (std::any_of(d.columns.begin(), d.columns.end(), same))
    throw std::invalid_argument("TimeSeriesFile::add_column: column '" + name + "' declared twice");
  h5::ScopedErrorSilence silence;
  if (auto it = std::find_if(d.pending.begin(), d.pending.end(), same); it != d.pending.end()) {
    if (it->units != units)
      throw std::runtime_error(d.where() + ": column '" + name + "' has units '" + it->units +
                               "' in the file but was declared with units '" + units + "'");
    d.columns.push_back(std::move(*it));
    d.pending.erase(it);
    return;
  }
  d.columns.push_back(d.create_column(name, units));
}

void TimeSeriesFile::append(double time, const std::vector<double>& values) {
  Impl& d = impl("append");
  if (!d.pending.empty()) {
    std::string names;
    for (const auto& c : d.pending) names += (names.empty() ? "'" : ", '") + c.name + "'";
    throw std::runtime_error(d.where() + ": column(s) " + names +
                             " exist in the file but were not declared again with add_column() after reopen");
  }
  if (values.size() != d.columns.size())
    throw std::invalid_argument("TimeSeriesFile::append: " + std::to_string(values.size()) +
                                " values for " + std::to_string(d.columns.size()) + " columns");
  if (!std::isfinite(time))
    throw std::invalid_argument("TimeSeriesFile::append: time is not finite");
  if (d.have_last && !(time > d.last_time))
    throw std::invalid_argument("TimeSeriesFile::append: time " + fmt_double(time) +
                                " is not after the previous row's time " + fmt_double(d.last_time));

  h5::ScopedErrorSilence silence;
  const hsize_t n = d.rows + 1;
  try {
    d.write_last(d.time, n, time);
    for (std::size_t i = 0; i < values.size(); ++i) d.write_last(d.columns[i], n, values[i]);
  } catch (...) {
    d.cut_back(d.rows);
    throw;
  }
  d.rows = n;
  d.last_time = time;
  d.have_last = true;
  d.appended = true;
}

void TimeSeriesFile::flush() {
  Impl& d = impl("flush");
  h5::ScopedErrorSilence silence;
  h5::check(H5Fflush(d.file.get(), H5F_SCOPE_LOCAL), "cannot flush " + d.where());
}

std::size_t TimeSeriesFile::rows() const { return impl_ ? impl_->rows : 0; }

}  // namespace dem

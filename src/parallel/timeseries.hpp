#pragma once
// Time-series output: one HDF5 file that rank 0 appends a row to per output step.
//
// Layout
//   /                 attribute "format" = "subsoil-dem timeseries 1"
//   /run              attributes "code_version", "created" (ISO 8601 UTC); dataset "deck" (string)
//   /timeseries/time  1-D extendible chunked doubles, attribute "units" = "s"   (column 0)
//   /timeseries/NAME  one such dataset per add_column(), same length as time, attribute "units"
//
// Only rank 0 may use this class; it makes no MPI calls (serial HDF5 calls on the default file
// access property list, which the parallel HDF5 build accepts). The header is HDF5-free (pimpl).
//
// Crash safety: flush() after each append (or every k appends). After the process is killed
// (even SIGKILL), the file opens in h5py/h5dump and holds every flushed row. The file is written
// with the default (earliest) format bounds on purpose: with H5F_LIBVER_LATEST (superblock v3) a
// killed writer leaves the "file is open for write" flag set and readers refuse the file until
// `h5clear -s` is run. A reader may open the file while the run is still writing (HDF5 1.10
// does not keep it locked), but may then see a half-written last row.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace dem {

class TimeSeriesFile {
 public:
  // Creates (truncating) PATH with groups /timeseries and /run, storing the deck text, the code
  // version and a creation time stamp; column "time" (units "s") is created. Throws
  // std::runtime_error if the file cannot be created.
  static TimeSeriesFile create(const std::string& path, const std::string& deck_text,
                               const std::string& code_version);

  // Opens an existing file to continue a restarted run. Rows with time > t_keep (strictly greater,
  // and not equal to t_keep within 1e-12 relative) are removed, so the series continues with no
  // gap and no duplicate row; rows left by a crash in the middle of an append (datasets of
  // unequal length) are cut to the common length. Throws std::runtime_error if the file is
  // missing or unreadable, is not a time-series file, or its stored deck text differs from
  // deck_text. Existing columns must be declared again with add_column() (same units) before the
  // first append.
  static TimeSeriesFile reopen(const std::string& path, const std::string& deck_text,
                               double t_keep);

  // Declares a column before the first append: a 1-D extendible chunked dataset
  // /timeseries/NAME of doubles with attribute "units". On a reopened file an existing column is
  // found and its units checked (std::runtime_error on mismatch); a new column on a reopened file
  // that already has rows is back-filled with NaN. Throws std::invalid_argument for an empty,
  // reserved ("time" or ".") or duplicate name or one containing '/', std::logic_error after the
  // first append.
  void add_column(const std::string& name, const std::string& units);

  // Appends one row: values in the order the columns were added (time excluded). Every dataset
  // grows by one. Throws std::invalid_argument if values.size() != number of columns, or time is
  // not finite or not strictly greater than the previous row's time (no duplicate rows);
  // std::runtime_error if a column of a reopened file has not been declared again, or HDF5 fails
  // (the datasets are then cut back to the previous row).
  void append(double time, const std::vector<double>& values);

  // H5Fflush: a crash after this leaves a readable file holding every row appended so far.
  void flush();

  std::size_t rows() const;

  ~TimeSeriesFile();  // closes every HDF5 handle (which also flushes)
  TimeSeriesFile(TimeSeriesFile&&) noexcept;
  TimeSeriesFile& operator=(TimeSeriesFile&&) noexcept;
  TimeSeriesFile(const TimeSeriesFile&) = delete;
  TimeSeriesFile& operator=(const TimeSeriesFile&) = delete;

 private:
  struct Impl;
  explicit TimeSeriesFile(std::unique_ptr<Impl> impl) noexcept;
  Impl& impl(const char* op);
  std::unique_ptr<Impl> impl_;
};

}  // namespace dem

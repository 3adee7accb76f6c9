#pragma once
// RAII ownership of HDF5 identifiers (hid_t) plus error helpers that turn a failed HDF5 call into a
// std::runtime_error carrying HDF5's own error-stack text. Header-only; needs <hdf5.h> (linked to
// dem_parallel through CMake). Includes no MPI itself, although the parallel HDF5 build's hdf5.h
// pulls in mpi.h, which is why this header belongs to src/parallel/.
#include <hdf5.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace dem::h5 {

// Owns one identifier; closes it with Close() exactly once. Move-only.
template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() noexcept = default;
  explicit Handle(hid_t id) noexcept : id_(id) {}
  ~Handle() { reset(); }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }

  hid_t get() const noexcept { return id_; }
  bool valid() const noexcept { return id_ >= 0; }
  explicit operator bool() const noexcept { return valid(); }

  // Gives up ownership without closing.
  hid_t release() noexcept { return std::exchange(id_, H5I_INVALID_HID); }
  // Closes the held identifier (errors ignored: used from destructors) and takes ownership of id.
  void reset(hid_t id = H5I_INVALID_HID) noexcept {
    if (id_ >= 0) Close(id_);
    id_ = id;
  }
  // Closes now and reports HDF5's status (for callers that want to see a failing H5Fclose).
  herr_t close() noexcept {
    herr_t status = 0;
    if (id_ >= 0) status = Close(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

using File = Handle<H5Fclose>;
using Group = Handle<H5Gclose>;
using Dataset = Handle<H5Dclose>;
using Dataspace = Handle<H5Sclose>;
using PropList = Handle<H5Pclose>;
using Attribute = Handle<H5Aclose>;
using Datatype = Handle<H5Tclose>;  // only for H5Tcopy/H5Tcreate/H5Dget_type results, never predefined types
using Object = Handle<H5Oclose>;    // generic H5Oopen result

// Switches HDF5's automatic error-stack printing off for a scope (restored on exit), so that a
// failure is reported once, through the exception built by error_text(), not also on stderr.
class ScopedErrorSilence {
 public:
  ScopedErrorSilence() noexcept {
    if (H5Eget_auto2(H5E_DEFAULT, &func_, &data_) >= 0) {
      saved_ = true;
      H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    }
  }
  ~ScopedErrorSilence() {
    if (saved_) H5Eset_auto2(H5E_DEFAULT, func_, data_);
  }
  ScopedErrorSilence(const ScopedErrorSilence&) = delete;
  ScopedErrorSilence& operator=(const ScopedErrorSilence&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
  bool saved_ = false;
};

// The current HDF5 error stack as one line ("desc; desc; ..."), outermost first. Must be called
// right after the failing call: the next HDF5 API call clears the stack.
inline std::string error_text() {
  std::string text;
  auto walk = [](unsigned n, const H5E_error2_t* err, void* out) -> herr_t {
    auto& s = *static_cast<std::string*>(out);
    if (n >= 6) return 0;  // the innermost entries add little but noise
    if (!s.empty()) s += "; ";
    s += err->desc ? err->desc : "?";
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, walk, &text);
  return text.empty() ? std::string("no HDF5 error details") : text;
}

[[noreturn]] inline void fail(const std::string& what) {
  throw std::runtime_error(what + " (HDF5: " + error_text() + ")");
}

// Throws std::runtime_error(what + HDF5's reason) if status < 0 (herr_t, htri_t or hid_t results).
template <class T>
inline T check(T status, const std::string& what) {
  if (status < 0) fail(what);
  return status;
}

// Wraps a newly created/opened identifier, throwing if the call failed.
template <class H>
inline H make(hid_t id, const std::string& what) {
  if (id < 0) fail(what);
  return H(id);
}

}  // namespace dem::h5

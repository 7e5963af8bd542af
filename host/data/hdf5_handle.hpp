// RAII ownership of HDF5 identifiers, and silencing of HDF5's own error printing.
#pragma once

#include <hdf5.h>

#include <utility>

namespace gladius::data_detail {

// Owns one hid_t and closes it with the H5*close matching its kind (file, group, dataset,
// attribute, dataspace, datatype, property list), so every exit path, exceptions included,
// releases the handle.
class Hid {
 public:
  Hid() = default;
  explicit Hid(hid_t id) : id_(id) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  Hid(Hid&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  Hid& operator=(Hid&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  ~Hid() { reset(); }

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  explicit operator bool() const { return valid(); }

  // Closes now; a file is closed before the rename that publishes it, and a failure to close
  // (a write that could not be flushed) must be reported rather than swallowed.
  herr_t close() {
    herr_t status = 0;
    if (id_ >= 0) {
      switch (H5Iget_type(id_)) {
        case H5I_FILE:
          status = H5Fclose(id_);
          break;
        case H5I_GROUP:
          status = H5Gclose(id_);
          break;
        case H5I_DATASET:
          status = H5Dclose(id_);
          break;
        case H5I_ATTR:
          status = H5Aclose(id_);
          break;
        case H5I_DATASPACE:
          status = H5Sclose(id_);
          break;
        case H5I_DATATYPE:
          status = H5Tclose(id_);
          break;
        case H5I_GENPROP_LST:
          status = H5Pclose(id_);
          break;
        default:
          status = H5Idec_ref(id_) < 0 ? -1 : 0;
          break;
      }
    }
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  void reset() { (void)close(); }
  hid_t id_ = H5I_INVALID_HID;
};

// While alive, HDF5 prints nothing to stderr: gladius reports every failure itself, as an
// exception naming the file and field, and an HDF5 error stack beside it would only confuse.
// The previous handler is restored afterwards so applications that want HDF5's output keep it.
class Hdf5ErrorSilencer {
 public:
  Hdf5ErrorSilencer() {
    H5Eget_auto2(H5E_DEFAULT, &old_func_, &old_data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  Hdf5ErrorSilencer(const Hdf5ErrorSilencer&) = delete;
  Hdf5ErrorSilencer& operator=(const Hdf5ErrorSilencer&) = delete;
  ~Hdf5ErrorSilencer() { H5Eset_auto2(H5E_DEFAULT, old_func_, old_data_); }

 private:
  H5E_auto2_t old_func_ = nullptr;
  void* old_data_ = nullptr;
};

}  // namespace gladius::data_detail

// An HDF5 id that the test closes at scope exit, for the tests that write their own HDF5 files
// (independent of the library's own handle type, so a test file's writing does not depend on
// the code under test).
#pragma once

#include <hdf5.h>

#include <stdexcept>

namespace gladius::test {

struct Hdf5Id {
  hid_t id;
  explicit Hdf5Id(hid_t i) : id(i) {
    if (id < 0) throw std::runtime_error("HDF5 call failed while writing a test file");
  }
  ~Hdf5Id() {
    switch (H5Iget_type(id)) {
      case H5I_FILE:
        H5Fclose(id);
        break;
      case H5I_GROUP:
        H5Gclose(id);
        break;
      case H5I_DATASET:
        H5Dclose(id);
        break;
      case H5I_DATATYPE:
        H5Tclose(id);
        break;
      case H5I_DATASPACE:
        H5Sclose(id);
        break;
      case H5I_ATTR:
        H5Aclose(id);
        break;
      default:
        H5Pclose(id);
    }
  }
  Hdf5Id(const Hdf5Id&) = delete;
  Hdf5Id& operator=(const Hdf5Id&) = delete;
  operator hid_t() const { return id; }
};

}  // namespace gladius::test

#include "host/data/hdf5_exit.hpp"

#include <hdf5.h>

namespace gladius::data_detail {

void skip_hdf5_exit_cleanup() {
  (void)H5dont_atexit();
}

}  // namespace gladius::data_detail

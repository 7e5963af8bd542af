// HDF5 shuts itself down from an atexit hook. After some corrupt files (an object header its
// metadata cache fails to decode, seen with HDF5 1.10.8) that shutdown finds a file it cannot
// close and prints "HDF5: infinite loop closing library" to stderr, under the program's own
// one-line error. A program that closes every HDF5 file it writes, as the gladius driver does,
// can skip the hook: nothing is left for it to flush.
#pragma once

namespace gladius::data_detail {

// Must run before any other HDF5 call of the process; later it has no effect. For programs,
// not for libraries: an application's own unclosed HDF5 files would no longer be flushed.
void skip_hdf5_exit_cleanup();

}  // namespace gladius::data_detail

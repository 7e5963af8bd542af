#!/usr/bin/env bash
# Builds the CUDA configuration HERE (the GPU machine has no package registry) into
# build-device/ and collects the shared libraries its binaries need beyond the base system into
# build-device/libs/, so that build-device/ can be carried to the GPU machine and run there
# with LD_LIBRARY_PATH=build-device/libs (bench/device_run.sh sets it).
#
#   bench/device_build.sh [extra cmake args...]      (from the repository root)
#
# JOBS (default 1) sets the build's parallelism; CPU_TESTS=0 builds no CPU test binaries.
# Links with --as-needed so that libraries nothing calls (e.g. cuBLAS, ~700 MB with cublasLt)
# do not become dependencies. Binaries plus libraries stay small (well under 64 MiB) so that
# they copy quickly to the GPU machine.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-device
jobs=${JOBS:-1}

cmake -S . -B "$build" -DGLADIUS_CUDA=ON -DCMAKE_CUDA_ARCHITECTURES=90 -DGLADIUS_WERROR=ON \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_EXE_LINKER_FLAGS="-Wl,--as-needed" -DCMAKE_SHARED_LINKER_FLAGS="-Wl,--as-needed" \
  "$@"
cmake --build "$build" -j"$jobs" --target gladius_lib gladius_cli gladius_gpu_tests \
  gladius_gpu_bench
# CPU test binaries too, when their sources build (they are not required for the GPU run;
# CPU_TESTS=0 skips them).
[ "${CPU_TESTS:-1}" = 0 ] || for t in $(cmake --build "$build" --target help | sed -n 's/^\.\.\. \(gladius_[a-z_]*_tests\)$/\1/p'); do
  [ "$t" = gladius_gpu_tests ] && continue
  cmake --build "$build" -j"$jobs" --target "$t" || echo "note: $t did not build; skipped"
done

mkdir -p "$build/libs"
# The base system of the GPU machine: glibc and the loader; libcuda comes from its driver.
base='^(linux-vdso|ld-linux|libc\.|libm\.|libdl\.|libpthread\.|librt\.|libresolv\.|libcuda\.)'
# Only where this build puts them: other folders under build-device/ may hold other builds
# (a VARIANT for bench/device_run.sh), whose libgladius must not replace this one's.
binaries=$(find "$build" "$build/tests" "$build/bench" -maxdepth 1 -type f -perm -u+x \( \
  -name 'gladius' -o -name 'gladius_*_tests' -o -name 'gladius_*_bench' \) -print)
gladius_libs=$(find "$build/host" -maxdepth 1 -type f -name 'libgladius.so*' -print)
binaries="$binaries $gladius_libs"
for bin in $binaries; do
  ldd "$bin" | awk '/=> \// {print $1, $3}' | while read -r name path; do
    if [[ ! "$name" =~ $base && "$path" != "$PWD/$build/libs/"* ]]; then
      cp -L "$path" "$build/libs/$name"
    fi
  done
done
for lib in $gladius_libs; do
  soname=$(objdump -p "$lib" | awk '/SONAME/ {print $2}')
  cp -L "$lib" "$build/libs/${soname:-$(basename "$lib")}"
done
echo "collected into $build/libs:"
ls -la "$build/libs"
for bin in $binaries; do
  if LD_LIBRARY_PATH="$build/libs" ldd "$bin" | grep -q 'not found'; then
    echo "WARNING: $bin still misses:"; LD_LIBRARY_PATH="$build/libs" ldd "$bin" | grep 'not found'
  fi
done
# What the GPU machine needs: binaries + libs (object files are not needed there).
size=$(du -cb "$build/libs" $binaries 2>/dev/null | tail -1 | cut -f1)
echo "binaries + libs: $((size / 1048576)) MiB"

set(gladius_cpu_sources
  cpu/adam_avx2.cpp
  cpu/adam_portable.cpp
  cpu/cpu_backend.cpp
  cpu/gemm_avx2.cpp
  cpu/gemm_portable.cpp
  cpu/mlp_chunks.cpp
  cpu/thread_pool.cpp
)
# The AVX2 kernels alone are compiled for AVX2 + FMA; the backend calls them only on CPUs that
# have both (gemm_kernels.hpp, cpu_has_avx2_fma), so the library still runs on any x86-64. No
# contraction: a product and a sum stay two roundings unless the code asks for an FMA, so Adam
# keeps the bits of the scalar code (docs/DESIGN.md §1.7).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set_source_files_properties(cpu/gemm_avx2.cpp cpu/adam_avx2.cpp
                              PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=off")
endif()

set(gladius_cuda_sources
  cuda/cuda_backend.cpp
)

// Replaced by the kernels of the CUDA backend.

set(gladius_export_sources
  export/sequential_tensors.cpp
  export/little_endian.cpp
  export/safetensors_writer.cpp
  export/zip_archive.cpp
  export/npz_writer.cpp
  export/onnx_writer.cpp
)

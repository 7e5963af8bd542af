// A trained network in the files other tools read (docs/DESIGN.md section 7): safetensors
// (PyTorch, JAX), ONNX (onnxruntime and every runtime that reads ONNX) and npz (numpy), so a
// Q network runs outside gladius.
//
// Every format names the tensors as a PyTorch nn.Sequential of Linear and ReLU layers names them:
// affine layer k is module 2k ("0.weight" [out, in], "0.bias" [out], "2.weight", ...), a ReLU
// at every odd index between them, so `torch.nn.Sequential(Linear, ReLU, ..., Linear)
// .load_state_dict(safetensors.torch.load_file(f))` loads the file as it is.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "gladius/mlp.hpp"

namespace gladius {

// One float32 tensor, row-major.
struct ExportedTensor {
  std::string name;
  std::vector<std::int64_t> shape;
  std::vector<float> values;
};

// Text key-value pairs stored beside the tensors (safetensors __metadata__, ONNX metadata_props).
using ExportMetadata = std::vector<std::pair<std::string, std::string>>;

// The weights and biases of one replica's parameters (MlpLayout(spec).stride() floats, as
// NetworkState::replica_params returns them), in nn.Sequential order and naming. Throws
// std::invalid_argument when `params` is shorter than the layout.
std::vector<ExportedTensor> sequential_tensors(const MlpSpec& spec,
                                               const std::vector<float>& params);

// The safetensors file: an 8-byte little-endian header length N, N bytes of JSON (per tensor its
// dtype "F32", shape and data_offsets; "__metadata__" the strings of `metadata`) padded with
// spaces to a multiple of 8, then the tensors' little-endian bytes back to back.
std::string safetensors_bytes(const std::vector<ExportedTensor>& tensors,
                              const ExportMetadata& metadata);

// One tensor as a .npy file (format 1.0, '<f4', C order, the header padded to 64 bytes).
std::string npy_bytes(const ExportedTensor& tensor);

// The npz file numpy.load reads: a zip archive (stored, no compression) of "<name>.npy" files.
// Throws std::invalid_argument when the archive would need ZIP64 (4 GiB or 65,535 members).
std::string npz_bytes(const std::vector<ExportedTensor>& tensors);

// An ONNX model (IR version 7, opset 13) computing the MLP: input "obs" [batch, input_dim]
// float32, a Gemm (transB = 1) per affine layer with a Relu after each hidden one, output "q"
// [batch, output_dim]; the tensors as initializers under their Sequential names.
std::string onnx_bytes(const MlpSpec& spec, const std::vector<ExportedTensor>& tensors,
                       const ExportMetadata& metadata, const std::string& producer_version);

}  // namespace gladius

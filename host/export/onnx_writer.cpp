// An ONNX ModelProto for the MLP, encoded by hand: the messages and field numbers are those of
// onnx/onnx.proto (ModelProto, GraphProto, NodeProto, AttributeProto, TensorProto,
// ValueInfoProto, TypeProto, TensorShapeProto, OperatorSetIdProto, StringStringEntryProto).
// The graph is y = Gemm(x, W, b, transB = 1) per affine layer (x W^T + b, the layout's W being
// out x in) with Relu after each hidden one: operators of the default domain, opset 13, which
// IR version 7 introduced.
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/network_export.hpp"
#include "host/export/little_endian.hpp"
#include "host/export/protobuf_encoder.hpp"

namespace gladius {
namespace {

using export_detail::ProtobufMessage;

constexpr std::int64_t kIrVersion = 7;
constexpr std::int64_t kOpset = 13;
constexpr std::int64_t kFloat = 1;         // TensorProto.DataType.FLOAT
constexpr std::int64_t kIntAttribute = 2;  // AttributeProto.AttributeType.INT

// ModelProto fields.
constexpr int kModelIrVersion = 1, kModelProducerName = 2, kModelProducerVersion = 3,
              kModelDocString = 6, kModelGraph = 7, kModelOpsetImport = 8, kModelMetadataProps = 14;
// GraphProto fields.
constexpr int kGraphNode = 1, kGraphName = 2, kGraphInitializer = 5, kGraphInput = 11,
              kGraphOutput = 12;
// NodeProto fields.
constexpr int kNodeInput = 1, kNodeOutput = 2, kNodeName = 3, kNodeOpType = 4, kNodeAttribute = 5;
// AttributeProto fields.
constexpr int kAttributeName = 1, kAttributeI = 3, kAttributeType = 20;
// TensorProto fields.
constexpr int kTensorDims = 1, kTensorDataType = 2, kTensorName = 8, kTensorRawData = 9;
// ValueInfoProto, TypeProto, TypeProto.Tensor, TensorShapeProto and its Dimension.
constexpr int kValueInfoName = 1, kValueInfoType = 2, kTypeTensorType = 1, kTensorElemType = 1,
              kTensorShape = 2, kShapeDim = 1, kDimValue = 1, kDimParam = 2;
// OperatorSetIdProto and StringStringEntryProto.
constexpr int kOpsetDomain = 1, kOpsetVersion = 2, kEntryKey = 1, kEntryValue = 2;

ProtobufMessage initializer(const ExportedTensor& t) {
  ProtobufMessage m;
  for (std::int64_t d : t.shape) m.integer(kTensorDims, d);
  m.integer(kTensorDataType, kFloat);
  m.bytes(kTensorName, t.name);
  std::string raw;
  export_detail::append_floats(raw, t.values);  // raw_data is little-endian by definition
  m.bytes(kTensorRawData, raw);
  return m;
}

// A float32 matrix of a named batch size and `columns` columns.
ProtobufMessage batch_value(const std::string& name, int columns) {
  ProtobufMessage batch, width, shape, tensor, type, value;
  batch.bytes(kDimParam, "batch");
  width.integer(kDimValue, columns);
  shape.message(kShapeDim, batch).message(kShapeDim, width);
  tensor.integer(kTensorElemType, kFloat).message(kTensorShape, shape);
  type.message(kTypeTensorType, tensor);
  value.bytes(kValueInfoName, name).message(kValueInfoType, type);
  return value;
}

ProtobufMessage node(const std::string& op, const std::string& name,
                     const std::vector<std::string>& inputs, const std::string& output) {
  ProtobufMessage m;
  for (const std::string& in : inputs) m.bytes(kNodeInput, in);
  m.bytes(kNodeOutput, output).bytes(kNodeName, name).bytes(kNodeOpType, op);
  return m;
}

}  // namespace

std::string onnx_bytes(const MlpSpec& spec, const std::vector<ExportedTensor>& tensors,
                       const ExportMetadata& metadata, const std::string& producer_version) {
  const MlpLayout layout(spec);
  if (tensors.size() != 2 * static_cast<std::size_t>(layout.num_layers())) {
    throw std::invalid_argument("onnx: " + std::to_string(tensors.size()) + " tensors for a " +
                                spec.describe() +
                                " network, expected a weight and a bias per layer");
  }
  ProtobufMessage graph;
  std::string x = "obs";
  for (int l = 0; l < layout.num_layers(); ++l) {
    const ExportedTensor& weight = tensors[2 * static_cast<std::size_t>(l)];
    const ExportedTensor& bias = tensors[2 * static_cast<std::size_t>(l) + 1];
    const bool last = l + 1 == layout.num_layers();
    const std::string gemm_out = last ? "q" : "linear" + std::to_string(l);
    ProtobufMessage gemm =
        node("Gemm", "gemm" + std::to_string(l), {x, weight.name, bias.name}, gemm_out);
    ProtobufMessage trans_b;
    trans_b.bytes(kAttributeName, "transB")
        .integer(kAttributeI, 1)
        .integer(kAttributeType, kIntAttribute);
    gemm.message(kNodeAttribute, trans_b);
    graph.message(kGraphNode, gemm);
    x = gemm_out;
    if (!last) {
      const std::string relu_out = "relu" + std::to_string(l);
      graph.message(kGraphNode, node("Relu", relu_out, {x}, relu_out));
      x = relu_out;
    }
  }
  graph.bytes(kGraphName, "gladius_mlp");
  for (const ExportedTensor& t : tensors) graph.message(kGraphInitializer, initializer(t));
  graph.message(kGraphInput, batch_value("obs", spec.input_dim));
  graph.message(kGraphOutput, batch_value("q", spec.output_dim));

  ProtobufMessage opset;
  opset.bytes(kOpsetDomain, "").integer(kOpsetVersion, kOpset);
  ProtobufMessage model;
  model.integer(kModelIrVersion, kIrVersion)
      .bytes(kModelProducerName, "gladius")
      .bytes(kModelProducerVersion, producer_version)
      .bytes(kModelDocString, "A " + spec.describe() +
                                  " ReLU MLP exported by gladius: q = f(obs), one row per "
                                  "observation")
      .message(kModelGraph, graph)
      .message(kModelOpsetImport, opset);
  for (const auto& [key, value] : metadata) {
    ProtobufMessage entry;
    entry.bytes(kEntryKey, key).bytes(kEntryValue, value);
    model.message(kModelMetadataProps, entry);
  }
  return model.encoded();
}

}  // namespace gladius

#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/network_export.hpp"

namespace gladius {

std::vector<ExportedTensor> sequential_tensors(const MlpSpec& spec,
                                               const std::vector<float>& params) {
  const MlpLayout layout(spec);
  if (spec.normalizes()) {
    throw std::invalid_argument("sequential_tensors: the " + spec.describe() +
                                " network has layer norm, which the export (a plain "
                                "nn.Sequential of Linear and ReLU) cannot express yet");
  }
  if (params.size() < layout.stride()) {
    throw std::invalid_argument("sequential_tensors: " + std::to_string(params.size()) +
                                " parameters, but a " + spec.describe() + " network has " +
                                std::to_string(layout.stride()) + " (padding included)");
  }
  std::vector<ExportedTensor> tensors;
  for (int l = 0; l < layout.num_layers(); ++l) {
    const LayerSlice& s = layout.layers()[static_cast<std::size_t>(l)];
    // nn.Sequential numbers its modules: Linear, ReLU, Linear, ...; the affine layers are the
    // even ones. The layout's W is out x in, row-major: nn.Linear's weight as it is.
    const std::string module = std::to_string(2 * l);
    const auto weight = params.begin() + static_cast<std::ptrdiff_t>(s.weight_offset);
    const auto bias = params.begin() + static_cast<std::ptrdiff_t>(s.bias_offset);
    tensors.push_back(
        {module + ".weight",
         {s.out, s.in},
         std::vector<float>(weight, weight + static_cast<std::ptrdiff_t>(s.out) * s.in)});
    tensors.push_back({module + ".bias", {s.out}, std::vector<float>(bias, bias + s.out)});
  }
  return tensors;
}

}  // namespace gladius

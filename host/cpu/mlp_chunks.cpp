// mlp_chunks.hpp: each layer is one product of gemm_kernels.hpp with its epilogue (bias and
// ReLU in the forward, the ReLU derivative in the backward), so no temporary matrix is written
// between a product and its elementwise step.
#include "host/cpu/mlp_chunks.hpp"

#include <algorithm>
#include <cmath>

namespace gladius::cpu {
namespace {

int widest(const MlpLayout& layout) {
  int w = 0;
  for (const LayerSlice& l : layout.layers()) w = std::max({w, l.in, l.out});
  return w;
}

const float* layer_input(const MlpLayout& layout, int l, int rows, const float* input,
                         const float* hidden) {
  return l == 0 ? input : hidden + static_cast<std::size_t>(rows) * layout.hidden_offset(l - 1);
}

// Zeroes the floats of a gradient slice that belong to no tensor (the layout's padding).
void zero_padding(const MlpLayout& layout, float* slice) {
  std::size_t end = 0;
  for (const LayerSlice& l : layout.layers()) {
    std::fill(slice + end, slice + l.weight_offset, 0.0f);
    end = l.weight_offset + static_cast<std::size_t>(l.out) * l.in;
    std::fill(slice + end, slice + l.bias_offset, 0.0f);
    end = l.bias_offset + static_cast<std::size_t>(l.out);
    if (l.normalized) {
      std::fill(slice + end, slice + l.gain_offset, 0.0f);
      end = l.gain_offset + static_cast<std::size_t>(l.out);
    }
  }
  std::fill(slice + end, slice + layout.stride(), 0.0f);
}

// Layer norm and ReLU of `count` rows of `width` units: z (in x_hat's place) becomes x_hat,
// inverse_sigma[r] = 1 / sqrt(var + eps), h = max(gain x_hat + shift, 0). Mean and variance
// are two passes over the row in unit order, so a row's result depends on that row alone.
void normalize_rows(int count, int width, const float* gain, const float* shift, float* x_hat,
                    float* inverse_sigma, float* h) {
  const float inv_width = 1.0f / static_cast<float>(width);
  for (int r = 0; r < count; ++r) {
    float* z = x_hat + static_cast<std::ptrdiff_t>(r) * width;
    float* out = h + static_cast<std::ptrdiff_t>(r) * width;
    float sum = 0.0f;
    for (int o = 0; o < width; ++o) sum += z[o];
    const float mean = sum * inv_width;
    float squares = 0.0f;
    for (int o = 0; o < width; ++o) squares += (z[o] - mean) * (z[o] - mean);
    const float inv_sigma = 1.0f / std::sqrt(squares * inv_width + MlpSpec::kLayerNormEpsilon);
    inverse_sigma[r] = inv_sigma;
    for (int o = 0; o < width; ++o) {
      z[o] = (z[o] - mean) * inv_sigma;
      out[o] = std::max(gain[o] * z[o] + shift[o], 0.0f);
    }
  }
}

// The backward of normalize_rows before the ReLU: g holds dL/d(gain x_hat + shift) (the ReLU
// mask already applied); adds the shift's and gain's gradients over the rows in row order into
// d_shift and d_gain (overwritten), then turns g into dL/dz in place:
//   dz = (a - mean(a) - x_hat mean(a x_hat)) / sigma,  a = gain g.
void normalize_rows_backward(int count, int width, const float* gain, const float* x_hat,
                             const float* inverse_sigma, float* g, float* d_shift, float* d_gain) {
  std::fill(d_shift, d_shift + width, 0.0f);
  std::fill(d_gain, d_gain + width, 0.0f);
  const float inv_width = 1.0f / static_cast<float>(width);
  for (int r = 0; r < count; ++r) {
    float* row = g + static_cast<std::ptrdiff_t>(r) * width;
    const float* xr = x_hat + static_cast<std::ptrdiff_t>(r) * width;
    float mean_a = 0.0f, mean_ax = 0.0f;
    for (int o = 0; o < width; ++o) {
      d_shift[o] += row[o];
      d_gain[o] += row[o] * xr[o];
      const float a = gain[o] * row[o];
      mean_a += a;
      mean_ax += a * xr[o];
    }
    mean_a *= inv_width;
    mean_ax *= inv_width;
    for (int o = 0; o < width; ++o)
      row[o] = (gain[o] * row[o] - mean_a - xr[o] * mean_ax) * inverse_sigma[r];
  }
}

}  // namespace

void PackedWeights::pack_forward(const MlpLayout& layout, const float* params) {
  forward_offsets_.clear();
  std::size_t total = 0;
  for (const LayerSlice& l : layout.layers()) {
    forward_offsets_.push_back(total);
    total += packed_panel_floats(l.in, l.out);
  }
  forward_.resize(total);
  for (int i = 0; i < layout.num_layers(); ++i) {
    const LayerSlice& l = layout.layers()[i];
    pack_panels(params + l.weight_offset, l.in, /*transposed=*/true, l.in, l.out,
                forward_.data() + forward_offsets_[i]);
  }
}

void PackedWeights::pack_backward(const MlpLayout& layout, const float* params, bool first_layer) {
  backward_offsets_.clear();
  std::size_t total = 0;
  for (int i = 0; i < layout.num_layers(); ++i) {
    const LayerSlice& l = layout.layers()[i];
    backward_offsets_.push_back(total);
    if (i > 0 || first_layer) total += packed_panel_floats(l.out, l.in);
  }
  backward_.resize(total);
  for (int i = first_layer ? 0 : 1; i < layout.num_layers(); ++i) {
    const LayerSlice& l = layout.layers()[i];
    pack_panels(params + l.weight_offset, l.in, /*transposed=*/false, l.out, l.in,
                backward_.data() + backward_offsets_[i]);
  }
}

void ChunkScratch::reserve_for(const MlpLayout& layout) {
  const std::size_t block = static_cast<std::size_t>(kChunkRows) * widest(layout);
  for (auto& g : grad) {
    if (g.size() < block) g.resize(block);
  }
  const std::size_t panel = packed_panel_floats(kChunkRows, widest(layout));
  if (panels.size() < panel) panels.resize(panel);
}

void forward_chunk(GemmFunction gemm, const MlpLayout& layout, const PackedWeights& weights,
                   const float* params, int rows, int row0, int count, const float* input,
                   float* hidden, float* output) {
  const int last = layout.num_layers() - 1;
  for (int l = 0; l <= last; ++l) {
    const LayerSlice& layer = layout.layers()[l];
    const float* x =
        layer_input(layout, l, rows, input, hidden) + static_cast<std::ptrdiff_t>(row0) * layer.in;
    float* y =
        (l == last ? output : hidden + static_cast<std::size_t>(rows) * layout.hidden_offset(l)) +
        static_cast<std::ptrdiff_t>(row0) * layer.out;
    // With layer norm the product z lands in x_hat's place and normalize_rows writes y.
    float* x_hat = layer.normalized
                       ? hidden + static_cast<std::size_t>(rows) * layout.normalized_offset(l) +
                             static_cast<std::ptrdiff_t>(row0) * layer.out
                       : nullptr;
    GemmArgs g;
    g.m = count;
    g.n = layer.out;
    g.k = layer.in;
    g.a = x;
    g.a_row = layer.in;
    g.a_col = 1;
    g.packed_layout(weights.forward(l));
    g.c = layer.normalized ? x_hat : y;
    g.ldc = layer.out;
    g.epilogue = layer.normalized ? Epilogue::kStore
                 : l == last      ? Epilogue::kBias
                                  : Epilogue::kBiasRelu;
    g.bias = params + layer.bias_offset;
    gemm(g);
    if (layer.normalized) {
      normalize_rows(
          count, layer.out, params + layer.gain_offset, params + layer.bias_offset, x_hat,
          hidden + static_cast<std::size_t>(rows) * layout.inverse_sigma_offset(l) + row0, y);
    }
  }
}

void backward_chunk(GemmFunction gemm, const MlpLayout& layout, const PackedWeights& weights,
                    const float* params, int rows, int row0, int count, const float* input,
                    const float* hidden, const float* grad_output, float* gradient_slice,
                    float* grad_input, ChunkScratch& scratch) {
  zero_padding(layout, gradient_slice);
  const int last = layout.num_layers() - 1;
  const float* g = grad_output + static_cast<std::ptrdiff_t>(row0) * layout.layers()[last].out;
  float* scratch_g = nullptr;  // g when it is a scratch block (every hidden layer's)
  for (int l = last; l >= 0; --l) {
    const LayerSlice& layer = layout.layers()[l];
    const float* x =
        layer_input(layout, l, rows, input, hidden) + static_cast<std::ptrdiff_t>(row0) * layer.in;
    if (layer.normalized) {
      // Shift and gain gradients, then g becomes dL/dz for the product's gradients below.
      const std::size_t block = static_cast<std::size_t>(rows);
      normalize_rows_backward(count, layer.out, params + layer.gain_offset,
                              hidden + block * layout.normalized_offset(l) +
                                  static_cast<std::ptrdiff_t>(row0) * layer.out,
                              hidden + block * layout.inverse_sigma_offset(l) + row0, scratch_g,
                              gradient_slice + layer.bias_offset,
                              gradient_slice + layer.gain_offset);
    }
    // dW = G^T X over the chunk's rows: A = G read transposed, B = X, read in place when its
    // rows are whole panels, else packed.
    GemmArgs dw;
    dw.m = layer.out;
    dw.n = layer.in;
    dw.k = count;
    dw.a = g;
    dw.a_row = 1;
    dw.a_col = layer.out;
    if (layer.in % kPanelWidth == 0) {
      dw.row_major_layout(x, layer.in);
    } else {
      pack_panels(x, layer.in, /*transposed=*/false, count, layer.in, scratch.panels.data());
      dw.packed_layout(scratch.panels.data());
    }
    dw.c = gradient_slice + layer.weight_offset;
    dw.ldc = layer.in;
    gemm(dw);
    // db = column sums of G, row by row, so each column is summed in row order (with layer
    // norm the shift's gradient, written above).
    if (!layer.normalized) {
      float* db = gradient_slice + layer.bias_offset;
      std::fill(db, db + layer.out, 0.0f);
      for (int r = 0; r < count; ++r) {
        const float* row = g + static_cast<std::ptrdiff_t>(r) * layer.out;
        for (int o = 0; o < layer.out; ++o) db[o] += row[o];
      }
    }
    if (l == 0 && grad_input == nullptr) break;
    // dX = G W, times the ReLU derivative [x > 0] when x is a hidden activation.
    float* next = l == 0 ? grad_input + static_cast<std::ptrdiff_t>(row0) * layer.in
                         : scratch.grad[l % 2].data();
    GemmArgs dx;
    dx.m = count;
    dx.n = layer.in;
    dx.k = layer.out;
    dx.a = g;
    dx.a_row = layer.out;
    dx.a_col = 1;
    dx.packed_layout(weights.backward(l));
    dx.c = next;
    dx.ldc = layer.in;
    if (l > 0) {
      dx.epilogue = Epilogue::kReluMask;
      dx.mask = x;
      dx.ldmask = layer.in;
    }
    gemm(dx);
    g = next;
    scratch_g = next;
  }
}

void reduce_slices(const float* slices, int count, std::size_t stride, std::size_t begin,
                   std::size_t end, float* out) {
  std::copy(slices + begin, slices + end, out + begin);
  for (int s = 1; s < count; ++s) {
    const float* slice = slices + static_cast<std::size_t>(s) * stride;
    for (std::size_t j = begin; j < end; ++j) out[j] += slice[j];
  }
}

void forward_rows(const MlpLayout& layout, int rows, const float* params, const float* input,
                  float* hidden, float* output) {
  static const GemmFunction gemm = best_gemm();
  thread_local PackedWeights weights;
  weights.pack_forward(layout, params);
  for (int row0 = 0; row0 < rows; row0 += kChunkRows) {
    forward_chunk(gemm, layout, weights, params, rows, row0, std::min(kChunkRows, rows - row0),
                  input, hidden, output);
  }
}

void backward_rows(const MlpLayout& layout, int rows, const float* params, const float* input,
                   const float* hidden, const float* grad_output, float* grad_params,
                   float* grad_input) {
  static const GemmFunction gemm = best_gemm();
  thread_local PackedWeights weights;
  thread_local ChunkScratch scratch;
  thread_local std::vector<float> slices;
  weights.pack_backward(layout, params, grad_input != nullptr);
  scratch.reserve_for(layout);
  const int chunks = chunk_count(rows);
  const std::size_t stride = layout.stride();
  if (chunks == 0) {
    std::fill(grad_params, grad_params + stride, 0.0f);
    return;
  }
  if (slices.size() < chunks * stride) slices.resize(chunks * stride);
  for (int c = 0; c < chunks; ++c) {
    const int row0 = c * kChunkRows;
    backward_chunk(gemm, layout, weights, params, rows, row0, std::min(kChunkRows, rows - row0),
                   input, hidden, grad_output, slices.data() + c * stride, grad_input, scratch);
  }
  reduce_slices(slices.data(), chunks, stride, 0, stride, grad_params);
}

}  // namespace gladius::cpu

// 3D convolution and pooling kernels for the CPU, where XLA's own are slow.
//
// Layouts are those of the Python side: input NDHWC, kernel DHWIO, output NDHWC, float32.
// The handlers check nothing: the wrappers in cpu_kernels.py check the shapes, dtypes and
// alignment named here at trace time.
//
// Sparse input (SparseConvForward, SparseConvKernelGradient): both passes visit only the nonzero
// input values, so their cost is (nonzeros x kernel volume x output channels) instead of
// (voxels x ...): a partial-view occupancy grid is ~3-5 % full. Each nonzero input value
// x[b, v, c] adds x * kernel[k, c, :] to output voxel u, where u * stride = v + pad_low - k.
//
// Dense forward pass (DenseConvForward), stride 1: the caller pads the input spatially (so every
// tap of every output voxel falls inside it) and the kernel's output channels to a multiple of
// 16. Eight neighbouring output voxels x 16 channels stay in registers over all taps and input
// channels. The input gradient of a convolution is one too (flipped kernel, padded gradient).
//
// Dense kernel gradient (DenseConvKernelGradient), stride 1: the caller pads the input
// spatially (so no tap falls outside it) and the output gradient's channels to a multiple of 16.
// For each tap, a block of the gradient (up to kGradientChannels input channels x 16) stays in
// registers while it sums over all output voxels of a sample.
//
// Kernel gradients are summed per sample, then over the samples in order, so that they do not
// depend on how the threads shared the work.
//
// The dense kernels in bfloat16 (DenseConvForwardBf16, DenseConvKernelGradientBf16), built only
// where the compiler targets AVX512-BF16: the same blocks on bfloat16 pairs, each multiplied into
// float sums by one vdpbf16ps (see Bfloat16Pairs); the caller packs the pairs.
//
// Max pooling (MaxPoolForward, MaxPoolBackward) over non-overlapping windows that tile the input:
// the forward pass records which element of each window was the first largest, the backward pass
// sends each gradient there, as XLA's select-and-scatter does.
//
// The first layer whole (SparseConvReluPoolForward, SparseConvReluPoolKernelGradient): a stride-1
// convolution of a one-channel sparse grid, its bias, ReLU and max pooling over windows of P^3
// with stride P (XLA's SAME pooling, windows clipped at the edges). The forward pass works
// through the convolution's output P depth slices at a time in a per-thread buffer, and pools
// each slab as it is done, so the full-size output (batch x 30^3 x 10 floats for the thesis net)
// never goes to memory. It records each window's
// first largest (as MaxPoolForward does), or -1 where ReLU makes the window's gradient zero. The
// backward pass takes the kernel's and the bias' gradients from those positions alone: it puts
// each window's gradient back at its position in a per-thread buffer of the convolution's output,
// then each nonzero input voxel, tap by tap, adds its value times the gradient at the output that
// tap reached. Both passes hold the features in whole vectors.
#include <immintrin.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace {

struct Geometry {
  int64_t batch, in[3], channels, taps[3], features, out[3], stride[3], pad[3];
};

Geometry MakeGeometry(ffi::Span<const int64_t> input, ffi::Span<const int64_t> kernel,
                      ffi::Span<const int64_t> output, int64_t sd, int64_t sh, int64_t sw,
                      int64_t pd, int64_t ph, int64_t pw) {
  Geometry g;
  g.batch = input[0];
  g.channels = input[4];
  g.features = kernel[4];
  for (int i = 0; i < 3; ++i) {
    g.in[i] = input[1 + i];
    g.taps[i] = kernel[i];
    g.out[i] = output[1 + i];
  }
  g.stride[0] = sd, g.stride[1] = sh, g.stride[2] = sw;
  g.pad[0] = pd, g.pad[1] = ph, g.pad[2] = pw;
  return g;
}

// Calls visit(input value, output voxel offset, kernel offset) for every (nonzero input value,
// kernel tap) pair of sample b whose output voxel lies in the output.
template <typename Visit>
void ForEachContribution(const Geometry& g, const float* x, int64_t b, Visit visit) {
  const int64_t in_voxels = g.in[0] * g.in[1] * g.in[2];
  const float* sample = x + b * in_voxels * g.channels;
  for (int64_t d = 0; d < g.in[0]; ++d)
    for (int64_t h = 0; h < g.in[1]; ++h)
      for (int64_t w = 0; w < g.in[2]; ++w)
        for (int64_t c = 0; c < g.channels; ++c) {
          const float value = sample[((d * g.in[1] + h) * g.in[2] + w) * g.channels + c];
          if (value == 0.0f) continue;
          for (int64_t i = 0; i < g.taps[0]; ++i) {
            const int64_t ud = d + g.pad[0] - i;
            if (ud < 0 || ud % g.stride[0] || ud / g.stride[0] >= g.out[0]) continue;
            for (int64_t j = 0; j < g.taps[1]; ++j) {
              const int64_t uh = h + g.pad[1] - j;
              if (uh < 0 || uh % g.stride[1] || uh / g.stride[1] >= g.out[1]) continue;
              for (int64_t k = 0; k < g.taps[2]; ++k) {
                const int64_t uw = w + g.pad[2] - k;
                if (uw < 0 || uw % g.stride[2] || uw / g.stride[2] >= g.out[2]) continue;
                const int64_t out_voxel =
                    ((b * g.out[0] + ud / g.stride[0]) * g.out[1] + uh / g.stride[1]) *
                        g.out[2] + uw / g.stride[2];
                const int64_t tap = ((i * g.taps[1] + j) * g.taps[2] + k) * g.channels + c;
                visit(value, out_voxel * g.features, tap * g.features);
              }
            }
          }
        }
}

// out[n] = sum over samples b, in order, of partial[b * size + n]: the same sums whatever the
// number of threads, so training is reproducible.
void SumSamples(const float* partial, int64_t batch, int64_t size, float* out) {
#pragma omp parallel for schedule(static)
  for (int64_t n = 0; n < size; ++n) {
    float total = 0.0f;
    for (int64_t b = 0; b < batch; ++b) total += partial[b * size + n];
    out[n] = total;
  }
}

ffi::Error Forward(ffi::Buffer<ffi::F32> x, ffi::Buffer<ffi::F32> kernel,
                   ffi::ResultBuffer<ffi::F32> y, int64_t sd, int64_t sh, int64_t sw,
                   int64_t pd, int64_t ph, int64_t pw) {
  const Geometry g = MakeGeometry(x.dimensions(), kernel.dimensions(), y->dimensions(), sd, sh,
                                  sw, pd, ph, pw);
  const float* in = x.typed_data();
  const float* weights = kernel.typed_data();
  float* out = y->typed_data();
  const int64_t features = g.features;
  const int64_t per_sample = g.out[0] * g.out[1] * g.out[2] * features;
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t b = 0; b < g.batch; ++b) {
    std::memset(out + b * per_sample, 0, per_sample * sizeof(float));
    ForEachContribution(g, in, b, [&](float value, int64_t o, int64_t t) {
      float* __restrict__ target = out + o;
      const float* __restrict__ source = weights + t;
#pragma omp simd
      for (int64_t f = 0; f < features; ++f) target[f] += value * source[f];
    });
  }
  return ffi::Error::Success();
}

ffi::Error KernelGradient(ffi::Buffer<ffi::F32> x, ffi::Buffer<ffi::F32> dy,
                          ffi::ResultBuffer<ffi::F32> dkernel, int64_t sd, int64_t sh,
                          int64_t sw, int64_t pd, int64_t ph, int64_t pw) {
  const Geometry g = MakeGeometry(x.dimensions(), dkernel->dimensions(), dy.dimensions(), sd,
                                  sh, sw, pd, ph, pw);
  const float* in = x.typed_data();
  const float* grad = dy.typed_data();
  float* out = dkernel->typed_data();
  const int64_t features = g.features;
  const int64_t size = g.taps[0] * g.taps[1] * g.taps[2] * g.channels * features;
  std::vector<float> partial(g.batch * size, 0.0f);
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t b = 0; b < g.batch; ++b) {
    float* sample = partial.data() + b * size;
    ForEachContribution(g, in, b, [&](float value, int64_t o, int64_t t) {
      float* __restrict__ target = sample + t;
      const float* __restrict__ source = grad + o;
#pragma omp simd
      for (int64_t f = 0; f < features; ++f) target[f] += value * source[f];
    });
  }
  SumSamples(partial.data(), g.batch, size, out);
  return ffi::Error::Success();
}

// The dense kernels' arithmetic, a type with the operations below. Float32: one float input
// times 16 float weights. With AVX512-BF16, Bfloat16Pairs: two bfloat16 inputs packed in 32 bits
// (neighbouring input channels in the forward pass, neighbouring voxels along w in the kernel
// gradient) times 16 such pairs, summed into 16 floats by one instruction (vdpbf16ps), twice the
// float32 multiply-adds a cycle. In both, Scalar is one packed input and one packed weight, so
// the layouts index alike, in Scalars; kPack is how many inputs a Scalar holds.
//
// A block of 16 output channels is kRows native vectors of floats: one with AVX-512, two with
// AVX2. The accumulators of a block must stay in registers (32 with AVX-512, 16 with AVX2), so
// the blocks are kBlock voxels x 16 channels, the kernel gradient's kGradientChannels input
// channels x 16.
#ifdef __AVX512F__
constexpr int kLanes = 16;
#else
constexpr int kLanes = 8;
#endif
constexpr int kRows = 16 / kLanes;
// Unaligned, and may alias floats: loads and stores through it keep the accumulators' addresses
// untaken, so that the compiler keeps them in registers.
typedef float Lanes __attribute__((vector_size(kLanes * sizeof(float)), aligned(4), may_alias));

struct Float32 {
  using Scalar = float;
  struct Weights { Lanes rows[kRows]; };
  using Sums = Weights;
  static constexpr int kPack = 1, kBlock = kLanes == 16 ? 8 : 6;
  static constexpr int kGradientChannels = kBlock;
  static Sums Zero() { return {}; }
  static Weights Load(const float* p) {
    Weights w;
#pragma GCC unroll 2
    for (int r = 0; r < kRows; ++r) w.rows[r] = reinterpret_cast<const Lanes*>(p)[r];
    return w;
  }
  static void Accumulate(Sums& sums, float input, const Weights& w) {
#pragma GCC unroll 2
    for (int r = 0; r < kRows; ++r) sums.rows[r] += input * w.rows[r];
  }
  static void Store(float* p, const Sums& sums) {
#pragma GCC unroll 2
    for (int r = 0; r < kRows; ++r) reinterpret_cast<Lanes*>(p)[r] = sums.rows[r];
  }
};

#ifdef __AVX512BF16__
struct Bfloat16Pairs {
  using Scalar = uint32_t;
  using Weights = __m512bh;
  using Sums = __m512;
  static constexpr int kPack = 2, kBlock = 10, kGradientChannels = 10;
  static Sums Zero() { return _mm512_setzero_ps(); }
  static Weights Load(const uint32_t* p) { return (__m512bh)_mm512_loadu_si512(p); }
  static void Accumulate(Sums& sums, uint32_t input, const Weights& w) {
    sums = _mm512_dpbf16_ps(sums, (__m512bh)_mm512_set1_epi32(static_cast<int>(input)), w);
  }
  static void Store(float* p, const Sums& sums) { _mm512_storeu_ps(p, sums); }
};
#endif

// V neighbouring output voxels along w, 16 output channels from f0: sums over taps and channels
// (channels in Scalars).
template <typename A, int V>
void DenseBlock(const typename A::Scalar* input, const typename A::Scalar* weights,
                float* target, const int64_t* in, const int64_t* taps, int64_t channels,
                int64_t features, int64_t b, int64_t d, int64_t h, int64_t w0, int64_t f0) {
  typename A::Sums sums[V];
#pragma GCC unroll 16
  for (int n = 0; n < V; ++n) sums[n] = A::Zero();
  for (int64_t i = 0; i < taps[0]; ++i)
    for (int64_t j = 0; j < taps[1]; ++j)
      for (int64_t k = 0; k < taps[2]; ++k) {
        const auto* v = input + (((b * in[1] + d + i) * in[2] + h + j) * in[3] + w0 + k) *
                                    channels;
        const auto* wt = weights + ((i * taps[1] + j) * taps[2] + k) * channels * features + f0;
        for (int64_t c = 0; c < channels; ++c, wt += features) {
          const typename A::Weights lanes = A::Load(wt);
#pragma GCC unroll 16
          for (int n = 0; n < V; ++n) A::Accumulate(sums[n], v[n * channels + c], lanes);
        }
      }
#pragma GCC unroll 16
  for (int n = 0; n < V; ++n) A::Store(target + n * features, sums[n]);
}

// The kernel gradient of C input channels from c0 x 16 output channels from f0, at tap (i, j, k),
// summed over the output voxels of sample b (along w, in Scalars of dy).
template <typename A, int C>
void GradientBlock(const typename A::Scalar* input, const typename A::Scalar* grad,
                   float* target, const int64_t* in, const int64_t* out, int64_t b, int64_t i,
                   int64_t j, int64_t k, int64_t c0, int64_t f0) {
  const int64_t channels = in[4], features = out[4];
  typename A::Sums sums[C];
#pragma GCC unroll 16
  for (int c = 0; c < C; ++c) sums[c] = A::Zero();
  for (int64_t d = 0; d < out[1]; ++d)
    for (int64_t h = 0; h < out[2]; ++h) {
      const auto* g = grad + (((b * out[1] + d) * out[2] + h) * out[3]) * features + f0;
      const auto* v = input + (((b * in[1] + d + i) * in[2] + h + j) * in[3] + k) * channels +
                      c0;
      for (int64_t w = 0; w < out[3]; ++w, g += features, v += A::kPack * channels) {
        const typename A::Weights lanes = A::Load(g);
#pragma GCC unroll 16
        for (int c = 0; c < C; ++c) A::Accumulate(sums[c], v[c], lanes);
      }
    }
#pragma GCC unroll 16
  for (int c = 0; c < C; ++c) A::Store(target + c * features, sums[c]);
}

// Tables of the blocks by width: DenseBlocks<A>(...)[n] is DenseBlock<A, n>, GradientBlocks<A>
// likewise, for n from 1 to the index sequence's length.
template <typename A>
using BlockFunction = void (*)(const typename A::Scalar*, const typename A::Scalar*, float*,
                               const int64_t*, const int64_t*, int64_t, int64_t, int64_t,
                               int64_t, int64_t, int64_t, int64_t);
template <typename A>
using GradientFunction = void (*)(const typename A::Scalar*, const typename A::Scalar*, float*,
                                  const int64_t*, const int64_t*, int64_t, int64_t, int64_t,
                                  int64_t, int64_t, int64_t);

template <typename A, size_t... N>
constexpr std::array<BlockFunction<A>, sizeof...(N) + 1> DenseBlocks(std::index_sequence<N...>) {
  return {nullptr, &DenseBlock<A, N + 1>...};
}
template <typename A, size_t... N>
constexpr std::array<GradientFunction<A>, sizeof...(N) + 1> GradientBlocks(
    std::index_sequence<N...>) {
  return {nullptr, &GradientBlock<A, N + 1>...};
}

// y = x * kernel, x padded spatially, in Scalars: x (B, D, H, W, C / kPack), kernel
// (kd, kh, kw, C / kPack, F), y (B, D', H', W', F) floats, F a multiple of 16.
template <typename A>
void DenseForward(const typename A::Scalar* input, ffi::Span<const int64_t> in_span,
                  const typename A::Scalar* weights, ffi::Span<const int64_t> taps_span,
                  float* result, ffi::Span<const int64_t> out) {
  static constexpr auto blocks_by_width =
      DenseBlocks<A>(std::make_index_sequence<A::kBlock>());
  const int64_t in[4] = {in_span[0], in_span[1], in_span[2], in_span[3]};
  const int64_t taps[3] = {taps_span[0], taps_span[1], taps_span[2]};
  const int64_t batch = in[0], channels = in_span[4], features = out[4];
  // Blocks of equal width (kBlock 8): 10 -> 5 + 5, 30 -> 8 + 8 + 7 + 7.
  const int64_t blocks = (out[3] + A::kBlock - 1) / A::kBlock;
#pragma omp parallel for collapse(2) schedule(dynamic, 4)
  for (int64_t b = 0; b < batch; ++b)
    for (int64_t d = 0; d < out[1]; ++d)
      for (int64_t h = 0; h < out[2]; ++h)
        for (int64_t block = 0, w0 = 0; block < blocks; ++block) {
          const int64_t width = (out[3] - w0) / (blocks - block);
          for (int64_t f0 = 0; f0 < features; f0 += 16)
            blocks_by_width[width](
                input, weights,
                result + (((b * out[1] + d) * out[2] + h) * out[3] + w0) * features + f0, in,
                taps, channels, features, b, d, h, w0, f0);
          w0 += width;
        }
}

// The kernel gradient (taps, C, F) floats of x (B, D, H, W, C) and dy (B, D', H', W'', F) in
// Scalars, x padded spatially; the taps are x's spatial shape less dy's plus 1, along w in
// inputs (W'' x kPack of them).
template <typename A>
void DenseKernelGradient(const typename A::Scalar* input, ffi::Span<const int64_t> in_span,
                         const typename A::Scalar* grad, ffi::Span<const int64_t> out_span,
                         float* result, ffi::Span<const int64_t> taps) {
  static constexpr auto blocks_by_width =
      GradientBlocks<A>(std::make_index_sequence<A::kGradientChannels>());
  const int64_t in[5] = {in_span[0], in_span[1], in_span[2], in_span[3], in_span[4]};
  const int64_t out[5] = {out_span[0], out_span[1], out_span[2], out_span[3], out_span[4]};
  const int64_t batch = in[0], channels = in[4], features = out[4];
  const int64_t size = taps[0] * taps[1] * taps[2] * channels * features;
  std::vector<float> partial(batch * size, 0.0f);
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t b = 0; b < batch; ++b)
    for (int64_t i = 0; i < taps[0]; ++i)
      for (int64_t j = 0; j < taps[1]; ++j)
        for (int64_t k = 0; k < taps[2]; ++k)
          for (int64_t c0 = 0; c0 < channels; c0 += A::kGradientChannels)
            for (int64_t f0 = 0; f0 < features; f0 += 16)
              blocks_by_width[std::min<int64_t>(A::kGradientChannels, channels - c0)](
                  input, grad,
                  partial.data() + b * size +
                      (((i * taps[1] + j) * taps[2] + k) * channels + c0) * features + f0,
                  in, out, b, i, j, k, c0, f0);
  SumSamples(partial.data(), batch, size, result);
}

// The handlers: float32 buffers for Float32, uint32 (bfloat16 pairs) for Bfloat16Pairs. The
// bfloat16 forward pass's x and kernel pair neighbouring input channels; its kernel gradient's x
// pairs each voxel with its neighbour along w (W inputs, one more in x), dy the output voxels 2m
// and 2m + 1.
template <typename A, ffi::DataType T>
ffi::Error DenseForwardHandler(ffi::Buffer<T> x, ffi::Buffer<T> kernel,
                               ffi::ResultBuffer<ffi::F32> y) {
  DenseForward<A>(x.typed_data(), x.dimensions(), kernel.typed_data(), kernel.dimensions(),
                  y->typed_data(), y->dimensions());
  return ffi::Error::Success();
}

template <typename A, ffi::DataType T>
ffi::Error DenseKernelGradientHandler(ffi::Buffer<T> x, ffi::Buffer<T> dy,
                                      ffi::ResultBuffer<ffi::F32> dkernel) {
  DenseKernelGradient<A>(x.typed_data(), x.dimensions(), dy.typed_data(), dy.dimensions(),
                         dkernel->typed_data(), dkernel->dimensions());
  return ffi::Error::Success();
}

constexpr auto DenseForwardF32 = DenseForwardHandler<Float32, ffi::F32>;
constexpr auto DenseKernelGradientF32 = DenseKernelGradientHandler<Float32, ffi::F32>;
#ifdef __AVX512BF16__
constexpr auto DenseForwardBf16 = DenseForwardHandler<Bfloat16Pairs, ffi::U32>;
constexpr auto DenseKernelGradientBf16 = DenseKernelGradientHandler<Bfloat16Pairs, ffi::U32>;
#endif

ffi::Error MaxPoolForward(ffi::Buffer<ffi::F32> x, ffi::ResultBuffer<ffi::F32> y,
                          ffi::ResultBuffer<ffi::S32> argmax) {
  const auto in = x.dimensions(), out = y->dimensions();
  const int64_t batch = in[0], channels = in[4];
  const int64_t win[3] = {in[1] / out[1], in[2] / out[2], in[3] / out[3]};
  const float* input = x.typed_data();
  float* result = y->typed_data();
  int32_t* where = argmax->typed_data();
#pragma omp parallel for
  for (int64_t b = 0; b < batch; ++b)
    for (int64_t d = 0; d < out[1]; ++d)
      for (int64_t h = 0; h < out[2]; ++h)
        for (int64_t w = 0; w < out[3]; ++w) {
          const int64_t o = (((b * out[1] + d) * out[2] + h) * out[3] + w) * channels;
          float* __restrict__ best = result + o;
          int32_t* __restrict__ at = where + o;
          for (int64_t i = 0; i < win[0]; ++i)
            for (int64_t j = 0; j < win[1]; ++j)
              for (int64_t k = 0; k < win[2]; ++k) {
                const int64_t v = (((b * in[1] + d * win[0] + i) * in[2] + h * win[1] + j) *
                                       in[3] + w * win[2] + k) * channels;
                const float* __restrict__ value = input + v;
                if (i == 0 && j == 0 && k == 0) {
                  for (int64_t c = 0; c < channels; ++c)
                    best[c] = value[c], at[c] = static_cast<int32_t>(v + c);
                  continue;
                }
                for (int64_t c = 0; c < channels; ++c) {
                  const bool larger = value[c] > best[c];  // strictly: the first maximum wins
                  best[c] = larger ? value[c] : best[c];
                  at[c] = larger ? static_cast<int32_t>(v + c) : at[c];
                }
              }
        }
  return ffi::Error::Success();
}

ffi::Error MaxPoolBackward(ffi::Buffer<ffi::F32> dy, ffi::Buffer<ffi::S32> argmax,
                           ffi::ResultBuffer<ffi::F32> dx) {
  const int64_t outputs = dy.element_count(), inputs = dx->element_count();
  const float* grad = dy.typed_data();
  const int32_t* where = argmax.typed_data();
  float* result = dx->typed_data();
  std::memset(result, 0, inputs * sizeof(float));
  // Windows do not overlap: no two outputs send to one input.
#pragma omp parallel for
  for (int64_t n = 0; n < outputs; ++n) result[where[n]] = grad[n];
  return ffi::Error::Success();
}

// The fused first layer's shapes: the input's, the kernel's taps, the convolution's padding (low)
// and output, and the pooling's window, padding (low: XLA's SAME may start a window before the
// first voxel) and output.
struct PoolGeometry {
  int64_t batch, in[3], taps[3], features, pad[3], out[3], window, low[3], pooled[3];
  int64_t out_voxels() const { return out[0] * out[1] * out[2]; }
  int64_t pooled_sample() const { return pooled[0] * pooled[1] * pooled[2] * features; }
};

PoolGeometry MakePoolGeometry(ffi::Span<const int64_t> input, ffi::Span<const int64_t> kernel,
                              ffi::Span<const int64_t> pooled, int64_t pd, int64_t ph,
                              int64_t pw, int64_t od, int64_t oh, int64_t ow, int64_t window,
                              int64_t ld, int64_t lh, int64_t lw) {
  PoolGeometry g{input[0], {input[1], input[2], input[3]}, {kernel[0], kernel[1], kernel[2]},
                 kernel[4], {pd, ph, pw}, {od, oh, ow}, window, {ld, lh, lw},
                 {pooled[1], pooled[2], pooled[3]}};
  return g;
}

// Along h and w (axes 1 and 2), the lowest output index the taps of a stride-1 convolution reach
// from the input (or 0) and the span from there to the last they reach (or the output's end): a
// buffer that wide takes every tap without a bounds test.
struct TapReach {
  int64_t low[3] = {}, span[3] = {};
  explicit TapReach(const PoolGeometry& g) {
    for (int a = 1; a < 3; ++a) {
      low[a] = std::min<int64_t>(0, g.pad[a] - g.taps[a] + 1);
      span[a] = std::max(g.out[a] - 1, g.in[a] - 1 + g.pad[a]) - low[a] + 1;
    }
  }
};

ffi::Error SparseConvReluPoolForward(ffi::Buffer<ffi::F32> x, ffi::Buffer<ffi::F32> kernel,
                                     ffi::Buffer<ffi::F32> bias, ffi::ResultBuffer<ffi::F32> y,
                                     ffi::ResultBuffer<ffi::S32> argmax, int64_t pd, int64_t ph,
                                     int64_t pw, int64_t od, int64_t oh, int64_t ow,
                                     int64_t window, int64_t ld, int64_t lh, int64_t lw) {
  const PoolGeometry g = MakePoolGeometry(x.dimensions(), kernel.dimensions(), y->dimensions(),
                                          pd, ph, pw, od, oh, ow, window, ld, lh, lw);
  const int64_t features = g.features, p = g.window, plane = g.out[1] * g.out[2];
  const int64_t in_plane = g.in[1] * g.in[2], in_voxels = g.in[0] * in_plane;
  const float* input = x.typed_data();
  const float* weights = kernel.typed_data();
  const float* offsets = bias.typed_data();
  float* result = y->typed_data();
  int32_t* where = argmax->typed_data();
  // The slab, the kernel and the bias hold the features padded to whole vectors (`stride`), so
  // that each tap's scatter and the pooling are whole vector operations; the padding lanes are
  // computed, never stored. The slab's rows and columns reach as far as any tap sends, so that a
  // tap needs no bounds test: what lands outside the output is never pooled.
  const int64_t blocks = (features + kLanes - 1) / kLanes, stride = blocks * kLanes;
  const int64_t taps = g.taps[0] * g.taps[1] * g.taps[2];
  std::vector<float> padded_bias(stride, 0.0f), padded_weights(taps * stride, 0.0f);
  std::copy(offsets, offsets + features, padded_bias.begin());
  for (int64_t t = 0; t < taps; ++t)
    std::copy(weights + t * features, weights + (t + 1) * features,
              padded_weights.begin() + t * stride);
  const TapReach reach(g);
  const int64_t* low = reach.low;
  const int64_t columns = reach.span[2], slab_plane = reach.span[1] * columns;
#pragma omp parallel
  {
    std::vector<float> slab(p * slab_plane * stride);
    std::vector<int64_t> nonzero;
#pragma omp for schedule(dynamic, 1)
    for (int64_t b = 0; b < g.batch; ++b) {
      const float* sample = input + b * in_voxels;
      nonzero.clear();
      for (int64_t v = 0; v < in_voxels; ++v)
        if (sample[v] != 0.0f) nonzero.push_back(v);
      for (int64_t q = 0; q < g.pooled[0]; ++q) {
        const int64_t first = q * p - g.low[0];  // the slab's first output depth
        std::fill(slab.begin(), slab.end(), 0.0f);
        // The nonzero voxels (in order of depth) whose taps reach the slab's depths.
        const auto from = std::lower_bound(nonzero.begin(), nonzero.end(),
                                           (first - g.pad[0]) * in_plane);
        const auto to = std::lower_bound(from, nonzero.end(),
                                         (first + p - g.pad[0] + g.taps[0] - 1) * in_plane);
        for (auto it = from; it != to; ++it) {
          const int64_t v = *it;
          const int64_t d = v / in_plane, h = v / g.in[2] % g.in[1], w = v % g.in[2];
          const float value = sample[v];
          for (int64_t i = 0; i < g.taps[0]; ++i) {
            const int64_t ud = d + g.pad[0] - i;
            if (ud < std::max<int64_t>(first, 0) || ud >= std::min(first + p, g.out[0])) continue;
            // Tap (i, 0, 0)'s output voxel; tap (i, j, k) sends j rows and k columns before it.
            float* corner = slab.data() + ((ud - first) * slab_plane +
                                           (h + g.pad[1] - low[1]) * columns +
                                           (w + g.pad[2] - low[2])) * stride;
            const float* tap = padded_weights.data() + i * g.taps[1] * g.taps[2] * stride;
            for (int64_t j = 0; j < g.taps[1]; ++j)
              for (int64_t k = 0; k < g.taps[2]; ++k, tap += stride) {
                Lanes* target = reinterpret_cast<Lanes*>(corner - (j * columns + k) * stride);
                const Lanes* source = reinterpret_cast<const Lanes*>(tap);
                for (int64_t r = 0; r < blocks; ++r) target[r] += value * source[r];
              }
          }
        }
        for (int64_t qh = 0; qh < g.pooled[1]; ++qh)
          for (int64_t qw = 0; qw < g.pooled[2]; ++qw)
            for (int64_t f0 = 0; f0 < features; f0 += kLanes) {
              float best[kLanes];
              int32_t at[kLanes];
              std::fill(best, best + kLanes, -std::numeric_limits<float>::infinity());
              std::fill(at, at + kLanes, 0);
              const float* bias_block = padded_bias.data() + f0;
              for (int64_t i = 0; i < p; ++i) {
                const int64_t ud = first + i;
                if (ud < 0 || ud >= g.out[0]) continue;  // padding: XLA's -inf
                for (int64_t j = 0; j < p; ++j) {
                  const int64_t uh = qh * p - g.low[1] + j;
                  if (uh < 0 || uh >= g.out[1]) continue;
                  for (int64_t k = 0; k < p; ++k) {
                    const int64_t uw = qw * p - g.low[2] + k;
                    if (uw < 0 || uw >= g.out[2]) continue;
                    const float* value =
                        slab.data() + (i * slab_plane + (uh - low[1]) * columns +
                                       uw - low[2]) * stride + f0;
                    // The flat index of this voxel's feature f0 in the convolution's output.
                    const int32_t flat = static_cast<int32_t>(
                        (b * g.out_voxels() + ud * plane + uh * g.out[2] + uw) * features + f0);
#pragma omp simd
                    for (int f = 0; f < kLanes; ++f) {
                      const float z = value[f] + bias_block[f];  // as XLA adds the bias: last
                      const bool larger = z > best[f];  // strictly: the first maximum wins
                      best[f] = larger ? z : best[f];
                      at[f] = larger ? flat + f : at[f];
                    }
                  }
                }
              }
              const int64_t o = b * g.pooled_sample() +
                                ((q * g.pooled[1] + qh) * g.pooled[2] + qw) * features + f0;
              const int64_t width = std::min<int64_t>(kLanes, features - f0);
              for (int64_t f = 0; f < width; ++f) {
                result[o + f] = best[f] > 0.0f ? best[f] : 0.0f;
                where[o + f] = best[f] > 0.0f ? at[f] : -1;
              }
            }
      }
    }
  }
  return ffi::Error::Success();
}

ffi::Error SparseConvReluPoolKernelGradient(ffi::Buffer<ffi::F32> x, ffi::Buffer<ffi::S32> argmax,
                                            ffi::Buffer<ffi::F32> dy,
                                            ffi::ResultBuffer<ffi::F32> dkernel,
                                            ffi::ResultBuffer<ffi::F32> dbias, int64_t pd,
                                            int64_t ph, int64_t pw, int64_t od, int64_t oh,
                                            int64_t ow, int64_t window, int64_t ld, int64_t lh,
                                            int64_t lw) {
  const PoolGeometry g = MakePoolGeometry(x.dimensions(), dkernel->dimensions(),
                                          dy.dimensions(), pd, ph, pw, od, oh, ow, window, ld,
                                          lh, lw);
  const int64_t features = g.features;
  const int64_t in_voxels = g.in[0] * g.in[1] * g.in[2];
  const int64_t kernel_size = g.taps[0] * g.taps[1] * g.taps[2] * features;
  const int64_t size = kernel_size + features;  // the kernel's gradient, then the bias'
  const float* input = x.typed_data();
  const int32_t* where = argmax.typed_data();
  const float* grad = dy.typed_data();
  // `field`: the sample's gradient at the convolution's outputs (zero but at the windows'
  // maxima), the features padded to whole vectors. (nonzeros x taps) vector operations, as the
  // forward pass, instead of (windows x features x taps) scalar ones.
  const int64_t blocks = (features + kLanes - 1) / kLanes, stride = blocks * kLanes;
  const int64_t taps = g.taps[0] * g.taps[1] * g.taps[2];
  const int64_t padded_size = taps * stride;
  const TapReach reach(g);  // as the forward pass's slab: taps need no bounds test
  const int64_t* low = reach.low;
  const int64_t rows = reach.span[1], columns = reach.span[2], field_plane = rows * columns;
  // Where in sample b's field the maximum of window n lies: its voxel's offset, plus its feature.
  auto field_index = [&](int64_t n, int64_t b) {
    const int64_t voxel = where[n] / features - b * g.out_voxels();
    const int64_t ud = voxel / (g.out[1] * g.out[2]), uh = voxel / g.out[2] % g.out[1];
    return ((ud * rows + uh - low[1]) * columns + voxel % g.out[2] - low[2]) * stride +
           where[n] % features;
  };
  std::vector<float> partial(g.batch * size, 0.0f);
#pragma omp parallel
  {
    std::vector<float> field(g.out[0] * field_plane * stride, 0.0f), sums(padded_size);
#pragma omp for schedule(dynamic, 1)
    for (int64_t b = 0; b < g.batch; ++b) {
      const float* sample = input + b * in_voxels;
      float* bias_sums = partial.data() + b * size + kernel_size;
      const int64_t begin = b * g.pooled_sample(), end = begin + g.pooled_sample();
      for (int64_t n = begin; n < end; ++n) {
        if (where[n] < 0) continue;
        field[field_index(n, b)] = grad[n];  // windows do not overlap: one n per output
        bias_sums[where[n] % features] += grad[n];
      }
      std::fill(sums.begin(), sums.end(), 0.0f);
      for (int64_t d = 0; d < g.in[0]; ++d)
        for (int64_t h = 0; h < g.in[1]; ++h)
          for (int64_t w = 0; w < g.in[2]; ++w) {
            const float value = sample[(d * g.in[1] + h) * g.in[2] + w];
            if (value == 0.0f) continue;
            for (int64_t i = 0; i < g.taps[0]; ++i) {
              const int64_t ud = d + g.pad[0] - i;
              if (ud < 0 || ud >= g.out[0]) continue;
              const float* corner = field.data() + ((ud * rows + h + g.pad[1] - low[1]) *
                                                    columns + w + g.pad[2] - low[2]) * stride;
              float* tap = sums.data() + i * g.taps[1] * g.taps[2] * stride;
              for (int64_t j = 0; j < g.taps[1]; ++j)
                for (int64_t k = 0; k < g.taps[2]; ++k, tap += stride) {
                  const Lanes* source =
                      reinterpret_cast<const Lanes*>(corner - (j * columns + k) * stride);
                  Lanes* target = reinterpret_cast<Lanes*>(tap);
                  for (int64_t r = 0; r < blocks; ++r) target[r] += value * source[r];
                }
            }
          }
      float* kernel_sums = partial.data() + b * size;
      for (int64_t t = 0; t < taps; ++t)
        std::copy(sums.begin() + t * stride, sums.begin() + t * stride + features,
                  kernel_sums + t * features);
      for (int64_t n = begin; n < end; ++n)  // the field back to zeros for the next sample
        if (where[n] >= 0) field[field_index(n, b)] = 0.0f;
    }
  }
  std::vector<float> total(size);
  SumSamples(partial.data(), g.batch, size, total.data());
  std::memcpy(dkernel->typed_data(), total.data(), kernel_size * sizeof(float));
  std::memcpy(dbias->typed_data(), total.data() + kernel_size, features * sizeof(float));
  return ffi::Error::Success();
}

}  // namespace

#define VOXGRASP_ATTRS                                                                \
  .Attr<int64_t>("sd").Attr<int64_t>("sh").Attr<int64_t>("sw").Attr<int64_t>("pd")  \
      .Attr<int64_t>("ph").Attr<int64_t>("pw")

XLA_FFI_DEFINE_HANDLER_SYMBOL(SparseConvForward, Forward,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>() VOXGRASP_ATTRS);

XLA_FFI_DEFINE_HANDLER_SYMBOL(SparseConvKernelGradient, KernelGradient,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>() VOXGRASP_ATTRS);

XLA_FFI_DEFINE_HANDLER_SYMBOL(DenseConvKernelGradient, DenseKernelGradientF32,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(MaxPool3dForward, MaxPoolForward,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(MaxPool3dBackward, MaxPoolBackward,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(DenseConvForward, DenseForwardF32,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>());

#ifdef __AVX512BF16__
XLA_FFI_DEFINE_HANDLER_SYMBOL(DenseConvForwardBf16, DenseForwardBf16,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::U32>>()
                                  .Arg<ffi::Buffer<ffi::U32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(DenseConvKernelGradientBf16, DenseKernelGradientBf16,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::U32>>()
                                  .Arg<ffi::Buffer<ffi::U32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>());
#endif

#define VOXGRASP_POOL_ATTRS                                                             \
  .Attr<int64_t>("pd").Attr<int64_t>("ph").Attr<int64_t>("pw").Attr<int64_t>("od")      \
      .Attr<int64_t>("oh").Attr<int64_t>("ow").Attr<int64_t>("window").Attr<int64_t>("ld") \
      .Attr<int64_t>("lh").Attr<int64_t>("lw")

XLA_FFI_DEFINE_HANDLER_SYMBOL(SparseConvReluPool, SparseConvReluPoolForward,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>() VOXGRASP_POOL_ATTRS);

XLA_FFI_DEFINE_HANDLER_SYMBOL(SparseConvReluPoolGradient, SparseConvReluPoolKernelGradient,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>() VOXGRASP_POOL_ATTRS);

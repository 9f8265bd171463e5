// Conversions between mimic's activation layout ("c n h w": one channel's planes of the whole
// batch contiguous, tensor.h) and the layouts oneDNN's convolutions take on AVX-512 and AMX:
// "n h w c" (AMX, bf16 or fp32) and "n C h w 16c" (AVX-512 fp32: blocks of 16 channels). Both are
// a transpose of each sample's (channels x pixels) matrix into (pixels x G) rows of G channels,
// which AVX-512 does 16 x 16 in registers; oneDNN's generic reorder does it about 3x slower for
// mimic's strided layout (measured: 2.5 ms against ~0.8 ms for a 32x16x64x64 batch).
#pragma once

#include <cstdint>

namespace mimic::nn::layouts {

// True when this CPU runs the kernels below (AVX-512 F); otherwise callers keep oneDNN's reorder.
bool Available();

// Geometry of one conversion: n samples, c channels of hw pixels, in groups of g channels
// (g = c: "n h w c"; g = 16: "n C h w 16c", c a multiple of 16). g must be a multiple of 16.
struct Geometry {
  int n, c, hw, g;
};

// mimic -> grouped, fp32 or rounded to bf16 (round to nearest even, as oneDNN's reorder). The
// samples are shared among up to `threads` threads when the batch is large (parallel.h).
void ToGrouped(const Geometry& geo, const float* src, float* dst, int threads = 1);
void ToGroupedBf16(const Geometry& geo, const float* src, uint16_t* dst, int threads = 1);
// grouped fp32 -> mimic.
void FromGrouped(const Geometry& geo, const float* src, float* dst, int threads = 1);

// 2x2 max-pooling (stride 2) on the grouped fp32 layout, for a convolution whose ReLU is fused:
// `geo` is the input's geometry (hw = h * w, h and w even), `dst` the output's in the same
// grouping (hw / 4 pixels), `arg` per output element the tap that won (0 top left, 1 top right,
// 2 bottom left, 3 bottom right: the first maximum in that order, as MaxPool2d), or 4 when the
// maximum is not positive (after the ReLU: no gradient flows back through it).
void MaxPool2Grouped(const Geometry& geo, int w, const float* src, float* dst, uint8_t* arg, int threads = 1);
// Its backward: the output gradient `grad` (grouped, hw / 4 pixels) to the input's (grouped, every
// element written: the winning tap's gradient, zero elsewhere).
void MaxPool2GroupedBackward(const Geometry& geo, int w, const float* grad, const uint8_t* arg, float* dst,
                             int threads = 1);
// ReLU's backward on a grouped gradient, in place: zero where the (ReLU'd) output is not positive.
void MaskNonPositive(int64_t n, const float* out, float* grad, int threads = 1);

}  // namespace mimic::nn::layouts

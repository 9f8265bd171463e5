// Before the include (Eigen's headers are not involved here, but the intrinsics' internal
// "undefined" registers warn when inlined without optimisation, as in bf16.cc).
#pragma GCC diagnostic ignored "-Wuninitialized"
#include "layouts.h"

#include <immintrin.h>

#include "parallel.h"

namespace mimic::nn::layouts {

#define MIMIC_AVX512 __attribute__((target("avx512f,avx512bw,avx512vl,avx512bf16")))

bool Available() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bf16");
}

namespace {

// Transposes 16 rows of 16 floats in place (r[i][j] -> r[j][i]).
MIMIC_AVX512 inline void Transpose16(__m512 r[16]) {
  __m512 t[16];
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {
    r[i] = _mm512_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(1, 0, 1, 0));
    r[i + 1] = _mm512_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(3, 2, 3, 2));
    r[i + 2] = _mm512_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(1, 0, 1, 0));
    r[i + 3] = _mm512_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int i = 0; i < 16; i += 8) {
    for (int j = 0; j < 4; ++j) {
      t[i + j] = _mm512_shuffle_f32x4(r[i + j], r[i + j + 4], _MM_SHUFFLE(2, 0, 2, 0));
      t[i + j + 4] = _mm512_shuffle_f32x4(r[i + j], r[i + j + 4], _MM_SHUFFLE(3, 1, 3, 1));
    }
  }
  for (int j = 0; j < 8; ++j) {
    r[j] = _mm512_shuffle_f32x4(t[j], t[j + 8], _MM_SHUFFLE(2, 0, 2, 0));
    r[j + 8] = _mm512_shuffle_f32x4(t[j], t[j + 8], _MM_SHUFFLE(3, 1, 3, 1));
  }
}

// The row order Transpose16 leaves: after the three shuffle stages, row k of the result holds the
// original column kOrder[k]. Computed once by transposing the identity pattern.
struct Order {
  int column[16];
  MIMIC_AVX512 Order() {
    alignas(64) float in[16][16];
    for (int i = 0; i < 16; ++i) {
      for (int j = 0; j < 16; ++j) in[i][j] = float(j);
    }
    __m512 r[16];
    for (int i = 0; i < 16; ++i) r[i] = _mm512_load_ps(in[i]);
    Transpose16(r);
    for (int k = 0; k < 16; ++k) {
      alignas(64) float v[16];
      _mm512_store_ps(v, r[k]);
      column[k] = int(v[0]);
    }
  }
};

const Order& TheOrder() {
  static const Order order;
  return order;
}

// Scalar tail: pixels [p0, hw) of one (sample, group).
template <class Out, class Convert>
void TailTo(const float* src, size_t plane_stride, Out* dst, int g, int p0, int hw, Convert convert) {
  for (int p = p0; p < hw; ++p) {
    for (int j = 0; j < g; ++j) dst[size_t(p) * g + j] = convert(src[size_t(j) * plane_stride + p]);
  }
}

uint16_t RoundBf16(float x) {
  uint32_t u;
  __builtin_memcpy(&u, &x, 4);
  if ((u & 0x7fffffffu) > 0x7f800000u) return uint16_t((u >> 16) | 0x40u);
  u += 0x7fffu + ((u >> 16) & 1u);
  return uint16_t(u >> 16);
}

// For each (sample, group): src rows j = channel, stride plane_stride, pixels contiguous;
// dst rows p = pixel, g channels each.
// One sample s.
template <bool kBf16>
MIMIC_AVX512 void ToGroupedImpl(const Geometry& geo, const float* src, void* out, int s) {
  const Order& order = TheOrder();
  const size_t plane = size_t(geo.n) * geo.hw;  // from one channel's plane to the next
  const int groups = geo.c / geo.g;
  const int full = geo.hw / 16 * 16;
  {
    for (int gr = 0; gr < groups; ++gr) {
      const float* from = src + size_t(gr) * geo.g * plane + size_t(s) * geo.hw;
      const size_t base = (size_t(s) * groups + gr) * geo.hw * geo.g;
      for (int p0 = 0; p0 < full; p0 += 16) {
        for (int j0 = 0; j0 < geo.g; j0 += 16) {
          __m512 r[16];
          for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_ps(from + size_t(j0 + i) * plane + p0);
          Transpose16(r);  // r[k]: pixel p0 + order.column[k], channels j0..j0+15
          for (int k = 0; k < 16; ++k) {
            const size_t at = base + size_t(p0 + order.column[k]) * geo.g + j0;
            if constexpr (kBf16) {
              const __m256bh h = _mm512_cvtneps_pbh(r[k]);
              _mm256_storeu_si256(reinterpret_cast<__m256i*>(static_cast<uint16_t*>(out) + at),
                                  reinterpret_cast<const __m256i&>(h));
            } else {
              _mm512_storeu_ps(static_cast<float*>(out) + at, r[k]);
            }
          }
        }
      }
      if constexpr (kBf16) {
        TailTo(from, plane, static_cast<uint16_t*>(out) + base, geo.g, full, geo.hw, RoundBf16);
      } else {
        TailTo(from, plane, static_cast<float*>(out) + base, geo.g, full, geo.hw, [](float v) { return v; });
      }
    }
  }
}

MIMIC_AVX512 void FromGroupedImpl(const Geometry& geo, const float* src, float* dst, int s) {
  const Order& order = TheOrder();
  const size_t plane = size_t(geo.n) * geo.hw;
  const int groups = geo.c / geo.g;
  const int full = geo.hw / 16 * 16;
  {
    for (int gr = 0; gr < groups; ++gr) {
      float* to = dst + size_t(gr) * geo.g * plane + size_t(s) * geo.hw;
      const float* from = src + (size_t(s) * groups + gr) * geo.hw * geo.g;
      for (int p0 = 0; p0 < full; p0 += 16) {
        for (int j0 = 0; j0 < geo.g; j0 += 16) {
          __m512 r[16];
          for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_ps(from + size_t(p0 + i) * geo.g + j0);
          Transpose16(r);  // r[k]: channel j0 + order.column[k], pixels p0..p0+15
          for (int k = 0; k < 16; ++k) _mm512_storeu_ps(to + size_t(j0 + order.column[k]) * plane + p0, r[k]);
        }
      }
      for (int p = full; p < geo.hw; ++p) {
        for (int j = 0; j < geo.g; ++j) to[size_t(j) * plane + p] = from[size_t(p) * geo.g + j];
      }
    }
  }
}

// One sample of MaxPool2Grouped: 16 channels of an output pixel at a time.
MIMIC_AVX512 void Pool2Impl(const Geometry& geo, int w, const float* src, float* dst, uint8_t* arg, int s) {
  const int groups = geo.c / geo.g, h = geo.hw / w, ow = w / 2, oh = h / 2, ohw = oh * ow;
  const __m512 zero = _mm512_setzero_ps();
  for (int gr = 0; gr < groups; ++gr) {
    const float* in = src + (size_t(s) * groups + gr) * geo.hw * geo.g;
    const size_t out_base = (size_t(s) * groups + gr) * size_t(ohw) * geo.g;
    for (int oy = 0; oy < oh; ++oy) {
      for (int ox = 0; ox < ow; ++ox) {
        const float* t0 = in + (size_t(2 * oy) * w + 2 * ox) * geo.g;
        const float* t2 = t0 + size_t(w) * geo.g;
        const size_t at = out_base + (size_t(oy) * ow + ox) * geo.g;
        for (int j = 0; j < geo.g; j += 16) {
          __m512 best = _mm512_loadu_ps(t0 + j);
          __m128i which = _mm_setzero_si128();
          const __m512 b = _mm512_loadu_ps(t0 + geo.g + j), c = _mm512_loadu_ps(t2 + j),
                       d = _mm512_loadu_ps(t2 + geo.g + j);
          __mmask16 m = _mm512_cmp_ps_mask(b, best, _CMP_GT_OQ);
          best = _mm512_mask_blend_ps(m, best, b);
          which = _mm_mask_blend_epi8(m, which, _mm_set1_epi8(1));
          m = _mm512_cmp_ps_mask(c, best, _CMP_GT_OQ);
          best = _mm512_mask_blend_ps(m, best, c);
          which = _mm_mask_blend_epi8(m, which, _mm_set1_epi8(2));
          m = _mm512_cmp_ps_mask(d, best, _CMP_GT_OQ);
          best = _mm512_mask_blend_ps(m, best, d);
          which = _mm_mask_blend_epi8(m, which, _mm_set1_epi8(3));
          m = _mm512_cmp_ps_mask(best, zero, _CMP_GT_OQ);
          which = _mm_mask_blend_epi8(m, _mm_set1_epi8(4), which);
          _mm512_storeu_ps(dst + at + j, best);
          _mm_storeu_si128(reinterpret_cast<__m128i*>(arg + at + j), which);
        }
      }
    }
  }
}

MIMIC_AVX512 void Pool2BackwardImpl(const Geometry& geo, int w, const float* grad, const uint8_t* arg, float* out, int s) {
  const int groups = geo.c / geo.g, h = geo.hw / w, ow = w / 2, oh = h / 2, ohw = oh * ow;
  const __m512 zero = _mm512_setzero_ps();
  auto store = [&](size_t at, __m512 v) { _mm512_storeu_ps(out + at, v); };
  for (int gr = 0; gr < groups; ++gr) {
    const size_t in_base = (size_t(s) * groups + gr) * geo.hw * geo.g;
    const size_t out_base = (size_t(s) * groups + gr) * size_t(ohw) * geo.g;
    for (int oy = 0; oy < oh; ++oy) {
      for (int ox = 0; ox < ow; ++ox) {
        const size_t t0 = in_base + (size_t(2 * oy) * w + 2 * ox) * geo.g, t2 = t0 + size_t(w) * geo.g;
        const size_t at = out_base + (size_t(oy) * ow + ox) * geo.g;
        for (int j = 0; j < geo.g; j += 16) {
          const __m512 g = _mm512_loadu_ps(grad + at + j);
          const __m128i which = _mm_loadu_si128(reinterpret_cast<const __m128i*>(arg + at + j));
          store(t0 + j, _mm512_mask_blend_ps(_mm_cmpeq_epi8_mask(which, _mm_set1_epi8(0)), zero, g));
          store(t0 + geo.g + j, _mm512_mask_blend_ps(_mm_cmpeq_epi8_mask(which, _mm_set1_epi8(1)), zero, g));
          store(t2 + j, _mm512_mask_blend_ps(_mm_cmpeq_epi8_mask(which, _mm_set1_epi8(2)), zero, g));
          store(t2 + geo.g + j, _mm512_mask_blend_ps(_mm_cmpeq_epi8_mask(which, _mm_set1_epi8(3)), zero, g));
        }
      }
    }
  }
}

MIMIC_AVX512 void MaskImpl(int64_t b, int64_t e, const float* out, float* grad) {
  const __m512 zero = _mm512_setzero_ps();
  int64_t i = b;
  for (; i + 16 <= e; i += 16) {
    const __mmask16 m = _mm512_cmp_ps_mask(_mm512_loadu_ps(out + i), zero, _CMP_GT_OQ);
    _mm512_storeu_ps(grad + i, _mm512_maskz_mov_ps(m, _mm512_loadu_ps(grad + i)));
  }
  for (; i < e; ++i) grad[i] = out[i] > 0.0f ? grad[i] : 0.0f;
}

}  // namespace

void MaxPool2Grouped(const Geometry& geo, int w, const float* src, float* dst, uint8_t* arg, int threads) {
  const int64_t elements = int64_t(geo.n) * geo.c * geo.hw;
  parallel::ForEach(threads, geo.n, elements, [&](int s) { Pool2Impl(geo, w, src, dst, arg, s); });
}
void MaxPool2GroupedBackward(const Geometry& geo, int w, const float* grad, const uint8_t* arg, float* dst, int threads) {
  const int64_t elements = int64_t(geo.n) * geo.c * geo.hw;
  parallel::ForEach(threads, geo.n, elements, [&](int s) { Pool2BackwardImpl(geo, w, grad, arg, dst, s); });
}
void MaskNonPositive(int64_t n, const float* out, float* grad, int threads) {
  parallel::ForRange(threads, n, [&](int64_t b, int64_t e) { MaskImpl(b, e, out, grad); });
}

// Samples are converted apart: shared among the threads.
void ToGrouped(const Geometry& geo, const float* src, float* dst, int threads) {
  TheOrder();  // made before the threads start
  const int64_t elements = int64_t(geo.n) * geo.c * geo.hw;
  parallel::ForEach(threads, geo.n, elements, [&](int s) { ToGroupedImpl<false>(geo, src, dst, s); });
}
void ToGroupedBf16(const Geometry& geo, const float* src, uint16_t* dst, int threads) {
  TheOrder();
  const int64_t elements = int64_t(geo.n) * geo.c * geo.hw;
  parallel::ForEach(threads, geo.n, elements, [&](int s) { ToGroupedImpl<true>(geo, src, dst, s); });
}
void FromGrouped(const Geometry& geo, const float* src, float* dst, int threads) {
  TheOrder();
  const int64_t elements = int64_t(geo.n) * geo.c * geo.hw;
  parallel::ForEach(threads, geo.n, elements, [&](int s) { FromGroupedImpl(geo, src, dst, s); });
}

}  // namespace mimic::nn::layouts

// Before every include (Eigen includes the intrinsics too): GCC 12 warns that the intrinsics'
// internal "undefined" registers (_mm512_undefined_*) are used uninitialized when they are inlined
// without full optimisation (the sanitizer builds), a false positive (as in bf16.cc).
#pragma GCC diagnostic ignored "-Wuninitialized"
#include "mimic/nn/inference.h"

#include <immintrin.h>

#include <algorithm>
#include <cstring>
#include <unordered_map>
#include <vector>

#include <oneapi/dnnl/dnnl.hpp>

#include "dnnl_backend.h"
#include "mimic/error.h"
#include "mimic/nn/kernels.h"
#include "mimic/nn/layers.h"

namespace mimic::nn {

using dnnl::memory;
using Tag = memory::format_tag;
using Dt = memory::data_type;

namespace {

// A fully connected layer reads only its non-zero inputs' weights from this size on (the same
// threshold below which Linear keeps Eigen's inlined product).
bool Sparse(int in, int out) { return double(in) * out >= 65536.0; }

// ---- The sparse product: y = sum over the non-zero x_i of x_i * (row i of the weights) ----------
// The rows are the layer's weights transposed (row i: input i's weights for every output). With
// AVX-512: the non-zero inputs' indices and values found 16 at a time (VPCOMPRESSD into a
// register, no branch to mispredict on a ReLU's random zeros), then up to 128 outputs kept in
// registers while the rows stream by, the rows a few ahead prefetched; the terms are summed per
// block of rows, then the blocks' sums in block order (SparseProduct512); without AVX-512 in the
// input's memory order. Either way a fixed order: the same input gives the same bits. In bf16 the rows hold bf16 weights, 32 outputs per 64
// bytes interleaved (even halves: outputs 0-15, odd: 16-31) so that one load, a shift and a mask
// give two fp32 vectors.

#define MIMIC_AVX512 __attribute__((target("avx512f")))

// MIMIC_NN_ISA=avx2 stands for a CPU without AVX-512 (kernels.h): this code too then takes the
// path such a CPU would.
bool HasAvx512() { return __builtin_cpu_supports("avx512f") && ActiveKernels() != Kernels::kAvx2; }

uint16_t Bf16Bits(float x) {
  const float r = RoundToBf16(x);
  uint32_t u;
  std::memcpy(&u, &r, 4);
  return uint16_t(u >> 16);
}

float FromBf16(uint16_t h) {
  const uint32_t u = uint32_t(h) << 16;
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

// The non-zero entries of x: their indices and values (idx and val hold n + 16).
MIMIC_AVX512 int NonZeros(const float* x, int n, int* idx, float* val) {
  int count = 0, i = 0;
  __m512i at = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i sixteen = _mm512_set1_epi32(16);
  for (; i + 16 <= n; i += 16, at = _mm512_add_epi32(at, sixteen)) {
    const __m512 v = _mm512_loadu_ps(x + i);
    const __mmask16 m = _mm512_cmp_ps_mask(v, _mm512_setzero_ps(), _CMP_NEQ_UQ);
    // Compressed in a register, then stored whole: a compressing store to memory is microcoded
    // (slow) on AMD Zen 4.
    _mm512_storeu_si512(idx + count, _mm512_maskz_compress_epi32(m, at));
    _mm512_storeu_ps(val + count, _mm512_maskz_compress_ps(m, v));
    count += __builtin_popcount(unsigned(m));
  }
  for (; i < n; ++i) {
    if (x[i] != 0.0f) {
      idx[count] = i;
      val[count++] = x[i];
    }
  }
  return count;
}

MIMIC_AVX512 int NonZeros(const uint16_t* x, int n, int* idx, float* val) {
  int count = 0, i = 0;
  __m512i at = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i sixteen = _mm512_set1_epi32(16), magnitude = _mm512_set1_epi32(0x7fff);
  for (; i + 16 <= n; i += 16, at = _mm512_add_epi32(at, sixteen)) {
    const __m512i v = _mm512_cvtepu16_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + i)));
    const __mmask16 m = _mm512_test_epi32_mask(v, magnitude);
    _mm512_storeu_si512(idx + count, _mm512_maskz_compress_epi32(m, at));
    _mm512_storeu_ps(val + count, _mm512_castsi512_ps(_mm512_maskz_compress_epi32(m, _mm512_slli_epi32(v, 16))));
    count += __builtin_popcount(unsigned(m));
  }
  for (; i < n; ++i) {
    if ((x[i] & 0x7fffu) != 0) {
      idx[count] = i;
      val[count++] = FromBf16(x[i]);
    }
  }
  return count;
}

// Rows prefetched ahead (4, 8, 12, 16 and 32 measured alike here; L2 hints no better).
constexpr int kAhead = 4;

// Outputs [0, 16 * (kVectors - 1) + popcount(last)) of y from rows starting at `w` (stride ld).
template <int kVectors>
MIMIC_AVX512 void SparseRows(const float* w, size_t ld, const int* idx, const float* val, int count, __mmask16 last,
                             float* y) {
  __m512 acc[kVectors];
  for (int j = 0; j < kVectors; ++j) acc[j] = _mm512_setzero_ps();
  for (int k = 0; k < count; ++k) {
    const float* ahead = w + size_t(idx[std::min(k + kAhead, count - 1)]) * ld;
    for (int j = 0; j < kVectors; ++j) _mm_prefetch(reinterpret_cast<const char*>(ahead + 16 * j), _MM_HINT_T0);
    const float* row = w + size_t(idx[k]) * ld;
    const __m512 v = _mm512_set1_ps(val[k]);
    for (int j = 0; j + 1 < kVectors; ++j) acc[j] = _mm512_fmadd_ps(_mm512_loadu_ps(row + 16 * j), v, acc[j]);
    acc[kVectors - 1] = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(last, row + 16 * (kVectors - 1)), v, acc[kVectors - 1]);
  }
  for (int j = 0; j + 1 < kVectors; ++j) _mm512_storeu_ps(y + 16 * j, acc[j]);
  _mm512_mask_storeu_ps(y + 16 * (kVectors - 1), last, acc[kVectors - 1]);
}

__mmask16 Lanes(int n) { return n >= 16 ? __mmask16(0xffff) : n <= 0 ? __mmask16(0) : __mmask16((1u << n) - 1); }

// Outputs [0, width) of y (width <= 32 * kGroups) from bf16 rows starting at `w` (stride ld).
template <int kGroups>
MIMIC_AVX512 void SparseRowsBf16(const uint16_t* w, size_t ld, const int* idx, const float* val, int count, int width,
                                 float* y) {
  __m512 acc[2 * kGroups];
  for (int j = 0; j < 2 * kGroups; ++j) acc[j] = _mm512_setzero_ps();
  const __m512i high = _mm512_set1_epi32(int(0xffff0000u));
  for (int k = 0; k < count; ++k) {
    const uint16_t* ahead = w + size_t(idx[std::min(k + kAhead, count - 1)]) * ld;
    for (int g = 0; g < kGroups; ++g) _mm_prefetch(reinterpret_cast<const char*>(ahead + 32 * g), _MM_HINT_T0);
    const uint16_t* row = w + size_t(idx[k]) * ld;
    const __m512 v = _mm512_set1_ps(val[k]);
    for (int g = 0; g < kGroups; ++g) {
      const __m512i q = _mm512_loadu_si512(row + 32 * g);
      acc[2 * g] = _mm512_fmadd_ps(_mm512_castsi512_ps(_mm512_slli_epi32(q, 16)), v, acc[2 * g]);
      acc[2 * g + 1] = _mm512_fmadd_ps(_mm512_castsi512_ps(_mm512_and_si512(q, high)), v, acc[2 * g + 1]);
    }
  }
  for (int j = 0; j < 2 * kGroups; ++j) _mm512_mask_storeu_ps(y + 16 * j, Lanes(width - 16 * j), acc[j]);
}

// The layer's weights as the sparse product reads them. fp32: `rows` is out x inputs (column i:
// input i's weights). bf16: inputs rows of `ld` (out rounded up to 32) interleaved bf16 values.
struct SparseWeights {
  bool bf16 = false;
  int out = 0, inputs = 0;
  Matrix rows;
  std::vector<uint16_t> half;
  size_t ld = 0;
  // The blocks of rows (SparseProduct512): rows per block, the count, each block's first
  // non-zero input, its partial sums (128 outputs), and the direction of the next visit.
  int block_rows = 0, blocks = 0;
  std::vector<int> starts;
  std::vector<float> partial;
  bool reverse = false;
};

// Position of output o in a bf16 row.
size_t HalfSlot(int o) {
  const int g = o / 32, k = o % 32;
  return size_t(32 * g + (k < 16 ? 2 * k : 2 * (k - 16) + 1));
}

// weight: in x out (row i: input i's weights).
void SetSparseWeights(const Matrix& weight, SparseWeights& s) {
  s.out = int(weight.cols());
  s.inputs = int(weight.rows());
  const size_t row_bytes = s.bf16 ? 2 * size_t((s.out + 31) / 32 * 32) : 4 * size_t(s.out);
  s.block_rows = int(std::max<size_t>(1, (size_t(256) << 10) / row_bytes));
  s.blocks = std::max(1, (s.inputs + s.block_rows - 1) / s.block_rows);
  s.starts.assign(size_t(s.blocks) + 1, 0);
  s.partial.assign(size_t(s.blocks) * 128, 0.0f);
  if (s.bf16) {
    s.ld = size_t((s.out + 31) / 32 * 32);
    s.half.assign(s.ld * size_t(s.inputs), 0);
    for (int i = 0; i < s.inputs; ++i) {
      uint16_t* row = s.half.data() + size_t(i) * s.ld;
      for (int o = 0; o < s.out; ++o) row[HalfSlot(o)] = Bf16Bits(weight(i, o));
    }
  } else {
    s.rows = weight.transpose();
  }
}

// The rows in blocks of ~256 KB, each block's terms summed on their own and the blocks' partial
// sums added in block order: the blocks can then be visited in either order with the same result,
// and each call visits them in the order opposite to the last one's. The rows the last call read
// last are the ones still in L2 (2 MB here: less than the 2-4 MB a call reads), so they are read
// first (an LRU cache streamed in one direction each time keeps none of them).
template <typename X>
MIMIC_AVX512 void SparseProduct512(SparseWeights& w, const X* x, std::vector<int>& idx, std::vector<float>& val,
                                   float* y) {
  const int out = w.out, blocks = w.blocks;
  const int count = NonZeros(x, w.inputs, idx.data(), val.data());
  int* starts = w.starts.data();
  for (int b = 0, k = 0; b <= blocks; ++b) {
    const int first = std::min(b * w.block_rows, w.inputs);
    while (k < count && idx[k] < first) ++k;
    starts[b] = k;
  }
  starts[blocks] = count;
  float* partial = w.partial.data();
  for (int j0 = 0; j0 < out; j0 += 128) {
    const int width = std::min(128, out - j0);
    for (int t = 0; t < blocks; ++t) {
      const int b = w.reverse ? blocks - 1 - t : t;
      const int* bi = idx.data() + starts[b];
      const float* bv = val.data() + starts[b];
      const int n = starts[b + 1] - starts[b];
      float* py = partial + size_t(b) * 128;
      if (w.bf16) {
        const uint16_t* rows = w.half.data() + j0;
        switch ((width + 31) / 32) {
          case 1: SparseRowsBf16<1>(rows, w.ld, bi, bv, n, width, py); break;
          case 2: SparseRowsBf16<2>(rows, w.ld, bi, bv, n, width, py); break;
          case 3: SparseRowsBf16<3>(rows, w.ld, bi, bv, n, width, py); break;
          default: SparseRowsBf16<4>(rows, w.ld, bi, bv, n, width, py); break;
        }
        continue;
      }
      const int vectors = (width + 15) / 16;
      const int tail = width - 16 * (vectors - 1);
      const __mmask16 last = __mmask16(tail == 16 ? 0xffffu : (1u << tail) - 1u);
      const float* rows = w.rows.data() + j0;
      const size_t ld = size_t(out);
      switch (vectors) {
        case 1: SparseRows<1>(rows, ld, bi, bv, n, last, py); break;
        case 2: SparseRows<2>(rows, ld, bi, bv, n, last, py); break;
        case 3: SparseRows<3>(rows, ld, bi, bv, n, last, py); break;
        case 4: SparseRows<4>(rows, ld, bi, bv, n, last, py); break;
        case 5: SparseRows<5>(rows, ld, bi, bv, n, last, py); break;
        case 6: SparseRows<6>(rows, ld, bi, bv, n, last, py); break;
        case 7: SparseRows<7>(rows, ld, bi, bv, n, last, py); break;
        default: SparseRows<8>(rows, ld, bi, bv, n, last, py); break;
      }
    }
    for (int j = 0; j < width; j += 16) {
      const __mmask16 m = Lanes(width - j);
      __m512 sum = _mm512_maskz_loadu_ps(m, partial + j);
      for (int b = 1; b < blocks; ++b) sum = _mm512_add_ps(sum, _mm512_maskz_loadu_ps(m, partial + size_t(b) * 128 + j));
      _mm512_mask_storeu_ps(y + j0 + j, m, sum);
    }
  }
  w.reverse = !w.reverse;
}

float Value(const float* x, int i) { return x[i]; }
float Value(const uint16_t* x, int i) { return FromBf16(x[i]); }

// x: w.inputs values in memory order (float, or bf16 bits).
template <typename X>
void SparseProduct(SparseWeights& w, const X* x, std::vector<int>& idx, std::vector<float>& val, float* y) {
  if (HasAvx512()) {
    SparseProduct512(w, x, idx, val, y);
    return;
  }
  Eigen::Map<Eigen::VectorXf> acc(y, w.out);
  acc.setZero();
  for (int i = 0; i < w.inputs; ++i) {
    const float v = Value(x, i);
    if (v == 0.0f) continue;
    if (w.bf16) {
      const uint16_t* row = w.half.data() + size_t(i) * w.ld;
      for (int o = 0; o < w.out; ++o) acc[o] += v * FromBf16(row[HalfSlot(o)]);
    } else {
      acc.noalias() += v * w.rows.col(i);
    }
  }
}

// ---- Max-pooling in place of oneDNN's where 16 channels lie together ---------------------------
// (channels innermost, "n h w c" with a multiple of 16, or blocks of 16, "nChw16c"): a k x k
// window with stride k is then the maximum of k*k vectors of 16 channels. oneDNN's bf16 pooling
// took 23 us for the first 64x64x16 map here; this takes a few.
struct Pool16 {
  bool half = false;
  int blocks = 0, oh = 0, ow = 0, k = 0;
  int64_t src_block = 0, src_h = 0, src_w = 0;  // strides in elements
  int64_t dst_block = 0, dst_h = 0, dst_w = 0;
};

// The strides of a 4-D activation's 16-channel vectors, when it has them.
bool Vectors16(const memory::desc& d, int64_t* block, int64_t* h, int64_t* w) {
  const dnnl_memory_desc_t& raw = d.data;
  if (raw.ndims != 4 || raw.format_kind != dnnl_blocked || raw.dims[0] != 1) return false;
  const dnnl_blocking_desc_t& b = raw.format_desc.blocking;
  if (b.inner_nblks == 0 && b.strides[1] == 1 && raw.dims[1] % 16 == 0 && raw.padded_dims[1] == raw.dims[1]) {
    *block = 16;
  } else if (b.inner_nblks == 1 && b.inner_blks[0] == 16 && b.inner_idxs[0] == 1) {
    *block = b.strides[1];
  } else {
    return false;
  }
  *h = b.strides[2];
  *w = b.strides[3];
  return raw.offset0 == 0;
}

MIMIC_AVX512 inline __m512 Load16(const float* at) { return _mm512_loadu_ps(at); }
MIMIC_AVX512 inline __m512 Load16(const uint16_t* at) {
  return _mm512_castsi512_ps(
      _mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(at))), 16));
}
MIMIC_AVX512 inline void Store16(float* to, __m512 m) { _mm512_storeu_ps(to, m); }
// bf16 values in, so their fp32 maximum is one of them: its top half is exact.
MIMIC_AVX512 inline void Store16(uint16_t* to, __m512 m) {
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(to), _mm512_cvtepi32_epi16(_mm512_srli_epi32(_mm512_castps_si512(m), 16)));
}

template <typename T>
MIMIC_AVX512 void Pool16Run(const Pool16& p, const void* src, void* dst) {
  const T* in = static_cast<const T*>(src);
  T* out = static_cast<T*>(dst);
  for (int c = 0; c < p.blocks; ++c) {
    for (int y = 0; y < p.oh; ++y) {
      for (int x = 0; x < p.ow; ++x) {
        const T* first = in + c * p.src_block + int64_t(y) * p.k * p.src_h + int64_t(x) * p.k * p.src_w;
        __m512 m = Load16(first);
        for (int dy = 0; dy < p.k; ++dy) {
          for (int dx = 0; dx < p.k; ++dx) m = _mm512_max_ps(m, Load16(first + dy * p.src_h + dx * p.src_w));
        }
        Store16(out + c * p.dst_block + int64_t(y) * p.dst_h + int64_t(x) * p.dst_w, m);
      }
    }
  }
}

dnnl::primitive_attr ReluAfter(bool relu) {
  dnnl::primitive_attr attr;
  if (relu) {
    dnnl::post_ops ops;
    ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
    attr.set_post_ops(ops);
  }
  return attr;
}

}  // namespace

struct Inference::Plan {
  struct Step {
    enum Kind { kPrimitive, kLinear, kFlatRelu, kFlatTanh, kCopyOut, kPool } kind = kPrimitive;
    Pool16 pool;  // kPool: from x to y's memory
    dnnl::primitive primitive;
    std::string what;  // kPrimitive: what it is, for Describe
    std::unordered_map<int, memory> args;
    // A convolution: its weights, reordered from mimic's by Refresh.
    const Conv2d* conv = nullptr;
    memory weights, bias;
    // A fully connected layer: x (in) -> y (out). A sparse one after the convolutions reads their
    // output in oneDNN's memory ("c h w"; x_half: in bf16).
    const Linear* linear = nullptr;
    bool sparse = false, relu = false, x_half = false;
    Matrix weight, bias_row;  // copies (dense)
    SparseWeights rows;       // sparse
    const void* x = nullptr;
    float* y = nullptr;
    int size = 0;  // elements of an elementwise step (on y)
  };
  std::vector<Step> steps;
  memory input;                        // the sample, mimic's layout (one sample: "n c h w")
  std::vector<std::vector<float>> flat;  // flat features between fully connected layers
  std::vector<memory> memories;          // activations in oneDNN's layouts
  std::vector<int> indices;              // a sparse product's non-zero inputs ...
  std::vector<float> values;             // ... and their values
  Tensor out;
};

namespace {

bool IsRelu(Network& net, size_t i) { return i < net.layer_count() && net.layer(i).Describe() == "relu"; }

// The chain in bf16: on AMX tiles (measured: oneDNN's avx512_core_bf16 convolutions without
// tiles are slower than mimic's own VDPBF16PS kernels, which Bf16Inference runs).
bool Bf16Chain() { return ActiveKernels() == Kernels::kAmx; }

}  // namespace

Inference::Inference(Network& net, Precision precision) : net_(net), precision_(precision) {
  // Without the bf16 chain, Bf16Inference from the start (it says what the CPU lacks).
  if (precision_ == Precision::kBf16 && !Bf16Chain()) bf16_ = std::make_unique<Bf16Inference>(net_);
}

// Made at the first use: oneDNN's primitives are compiled then (milliseconds), not when a
// component is built (`mimic check` builds every component and runs none).
void Inference::MakePlan() {
  tried_ = true;
  Network& net = net_;
  const bool half = precision_ == Precision::kBf16;
  if (!dnnl_backend::Enabled() || net.layer_count() == 0 || (half && !Bf16Chain())) return;
  // One thread: oneDNN fixes a primitive's thread count when it is made (omp_get_max_threads()).
  dnnl_backend::ScopedThreads one(1);
  if (dynamic_cast<const Conv2d*>(&net.layer(0)) == nullptr) return;  // convolutional networks only
  const Dt act = half ? Dt::bf16 : Dt::f32;  // the activations in oneDNN's land
  auto plan = std::make_unique<Plan>();
  Plan& p = *plan;
  dnnl::engine& engine = dnnl_backend::Engine();
  const Shape& in = net.input_shape();
  p.input = memory(memory::desc({1, in.c, in.h, in.w}, Dt::f32, Tag::nchw), engine, DNNL_MEMORY_NONE);
  p.flat.reserve(net.layer_count() + 1);  // pointers into them are kept
  memory cur = p.input;  // the current activation, in oneDNN's land ...
  float* flat = nullptr;  // ... or flat features (after a fully connected layer, or to_flat)
  int flat_size = 0;
  bool flattened = false;  // Flatten seen, `cur` not yet converted
  // The activation `cur` in the layout `want`: a reorder step when they differ.
  auto staged = [&](const memory::desc& want) {
    if (want == cur.get_desc()) return cur;
    memory m(want, engine);
    Plan::Step s;
    s.primitive = dnnl::reorder(cur, m);
    s.what = "reorder";
    s.args = {{DNNL_ARG_FROM, cur}, {DNNL_ARG_TO, m}};
    p.steps.push_back(std::move(s));
    p.memories.push_back(m);
    return m;
  };
  // Leaves oneDNN's land: the activation as plain "c h w" floats (mimic's flat order).
  auto to_flat = [&]() {
    flattened = false;
    const memory::desc d = cur.get_desc();
    const memory::dims dims = d.dims();
    int size = 1;
    for (const auto v : dims) size *= int(v);
    p.flat.emplace_back(size_t(size));
    memory plain(memory::desc(dims, Dt::f32, dims.size() == 4 ? Tag::nchw : Tag::nc), engine, p.flat.back().data());
    Plan::Step s;
    s.primitive = dnnl::reorder(cur, plain);
    s.what = "reorder";
    s.args = {{DNNL_ARG_FROM, cur}, {DNNL_ARG_TO, plain}};
    p.steps.push_back(std::move(s));
    flat = p.flat.back().data();
    flat_size = size;
  };
  try {
    for (size_t i = 0; i < net.layer_count(); ++i) {
      Layer& layer = net.layer(i);
      const Shape& is = net.layer_shape(i);
      const Shape& os = net.layer_shape(i + 1);
      if (const auto* conv = dynamic_cast<const Conv2d*>(&layer)) {
        if (flat != nullptr || flattened) return;  // a convolution after flat features: not planned
        const bool relu = IsRelu(net, i + 1);
        const int k = conv->kernel(), st = conv->stride(), pad = conv->padding();
        const dnnl::convolution_forward::desc d(
            dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
            memory::desc({1, is.c, is.h, is.w}, act, Tag::any), memory::desc({os.c, is.c, k, k}, act, Tag::any),
            memory::desc({os.c}, Dt::f32, Tag::x), memory::desc({1, os.c, os.h, os.w}, act, Tag::any), {st, st},
            {pad, pad}, {pad, pad});
        const dnnl::convolution_forward::primitive_desc pd(d, ReluAfter(relu), engine);
        const memory src = staged(pd.src_desc());
        Plan::Step s;
        s.conv = conv;
        s.weights = memory(pd.weights_desc(), engine);
        s.bias = memory(memory::desc({os.c}, Dt::f32, Tag::x), engine);
        memory dst(pd.dst_desc(), engine);
        s.primitive = dnnl::convolution_forward(pd);
        s.what = std::string("convolution(") + pd.impl_info_str() + ")";
        s.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, s.weights}, {DNNL_ARG_BIAS, s.bias}, {DNNL_ARG_DST, dst}};
        p.steps.push_back(std::move(s));
        p.memories.push_back(dst);
        cur = dst;
        if (relu) ++i;
      } else if (const auto* pool = dynamic_cast<const MaxPool2d*>(&layer)) {
        if (flat != nullptr || flattened) return;
        const int k = pool->window();
        int64_t sb, sh, sw, db, dh, dw;
        if (HasAvx512() && Vectors16(cur.get_desc(), &sb, &sh, &sw)) {
          // The same layout for the output (nhwc, or nChw16c).
          const Tag tag = sb == 16 ? Tag::nhwc : Tag::nChw16c;
          memory dst(memory::desc({1, os.c, os.h, os.w}, act, tag), engine);
          if (Vectors16(dst.get_desc(), &db, &dh, &dw)) {
            Plan::Step s;
            s.kind = Plan::Step::kPool;
            s.pool = {half, (os.c + 15) / 16, os.h, os.w, k, sb, sh, sw, db, dh, dw};
            s.x = cur.get_data_handle();
            s.y = static_cast<float*>(dst.get_data_handle());
            p.steps.push_back(std::move(s));
            p.memories.push_back(dst);
            cur = dst;
            continue;
          }
        }
        const dnnl::pooling_forward::desc d(dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max,
                                            cur.get_desc(), memory::desc({1, os.c, os.h, os.w}, act, Tag::any),
                                            {k, k}, {k, k}, {0, 0}, {0, 0});
        const dnnl::pooling_forward::primitive_desc pd(d, engine);
        const memory src = staged(pd.src_desc());
        memory dst(pd.dst_desc(), engine);
        Plan::Step s;
        s.primitive = dnnl::pooling_forward(pd);
        s.what = std::string("pooling(") + pd.impl_info_str() + ")";
        s.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, dst}};
        p.steps.push_back(std::move(s));
        p.memories.push_back(dst);
        cur = dst;
      } else if (layer.Describe() == "relu" || layer.Describe() == "tanh") {
        const bool relu = layer.Describe() == "relu";
        if (flattened) to_flat();
        Plan::Step s;
        if (flat != nullptr) {
          s.kind = relu ? Plan::Step::kFlatRelu : Plan::Step::kFlatTanh;
          s.y = flat;
          s.size = flat_size;
        } else {
          if (!relu) return;  // tanh in oneDNN's land: its own approximation; not planned
          const dnnl::eltwise_forward::desc d(dnnl::prop_kind::forward_inference, dnnl::algorithm::eltwise_relu,
                                              cur.get_desc(), 0.0f, 0.0f);
          s.primitive = dnnl::eltwise_forward(dnnl::eltwise_forward::primitive_desc(d, engine));
          s.what = "relu";
          s.args = {{DNNL_ARG_SRC, cur}, {DNNL_ARG_DST, cur}};
        }
        p.steps.push_back(std::move(s));
      } else if (layer.Describe() == "flatten") {
        if (flat == nullptr) flattened = true;
      } else if (const auto* linear = dynamic_cast<const Linear*>(&layer)) {
        Plan::Step s;
        s.kind = Plan::Step::kLinear;
        s.linear = linear;
        s.sparse = Sparse(linear->in_features(), linear->out_features());
        s.rows.bf16 = half;
        if (flat == nullptr) {  // after the convolutions (1x1 maps: without Flatten)
          if (s.sparse) {
            // In mimic's order ("c h w"), kept in the chain's precision: one channel's zeros
            // (after a ReLU they come in runs per channel) then skip whole runs of rows, which
            // the hardware prefetcher does not fetch (read in a blocked layout's order, "h w c",
            // the same zeros are scattered and it fetches most rows anyway: fp32 0.476-0.516 ms
            // against 0.492-0.532, bf16 0.189-0.200 against 0.215-0.253, alternating).
            flattened = false;
            const memory::dims dims = cur.get_desc().dims();
            cur = staged(memory::desc(dims, act, dims.size() == 4 ? Tag::nchw : Tag::nc));
            int elements = 1;
            for (const auto v : dims) elements *= int(v);
            if (elements != linear->in_features()) return;
            s.x = cur.get_data_handle();
            s.x_half = half;
          } else {
            to_flat();
          }
        }
        if (flat != nullptr) {
          if (flat_size != linear->in_features()) return;
          s.x = flat;
        }
        const size_t inputs = size_t(linear->in_features());
        p.indices.resize(std::max(p.indices.size(), inputs + 16));
        p.values.resize(std::max(p.values.size(), inputs + 16));
        s.relu = IsRelu(net, i + 1);
        p.flat.emplace_back(size_t(linear->out_features()));
        s.y = p.flat.back().data();
        flat = s.y;
        flat_size = linear->out_features();
        const bool fused = s.relu;
        p.steps.push_back(std::move(s));
        if (fused) ++i;
      } else {
        return;  // a layer this does not plan: Network::Forward runs everything
      }
    }
    if (flattened) to_flat();
    p.out.Resize(1, net.output_shape());
    if (flat == nullptr) {
      // The output in oneDNN's land: to mimic's layout (one sample: "n c h w") in `out`.
      const memory::dims dims = cur.get_desc().dims();
      memory plain(memory::desc(dims, Dt::f32, Tag::nchw), engine, p.out.m.data());
      Plan::Step s;
      s.primitive = dnnl::reorder(cur, plain);
      s.what = "reorder";
      s.args = {{DNNL_ARG_FROM, cur}, {DNNL_ARG_TO, plain}};
      p.steps.push_back(std::move(s));
    } else {
      Plan::Step s;
      s.kind = Plan::Step::kCopyOut;
      s.x = flat;
      s.size = flat_size;
      p.steps.push_back(std::move(s));
    }
  } catch (const dnnl::error&) {
    return;  // oneDNN has no primitive for a layer's shape here: Network::Forward
  }
  plan_ = std::move(plan);
}

Inference::~Inference() = default;

bool Inference::planned() {
  if (!tried_) MakePlan();
  return plan_ != nullptr;
}

std::string Inference::Describe() {
  if (!planned()) return precision_ == Precision::kBf16 ? "bf16_inference" : "network";
  std::string out;
  for (const Plan::Step& s : plan_->steps) {
    if (!out.empty()) out += " > ";
    switch (s.kind) {
      case Plan::Step::kPrimitive:
        out += s.what;
        break;
      case Plan::Step::kLinear:
        out += std::string(s.sparse ? "sparse_linear(" : "linear(") + std::to_string(s.linear->in_features()) + "->" +
               std::to_string(s.linear->out_features()) + (s.relu ? ", relu)" : ")");
        break;
      case Plan::Step::kFlatRelu: out += "relu"; break;
      case Plan::Step::kFlatTanh: out += "tanh"; break;
      case Plan::Step::kCopyOut: out += "copy_out"; break;
      case Plan::Step::kPool: out += "pool16"; break;
    }
  }
  return out;
}

void Inference::Refresh() {
  if (bf16_) bf16_->Refresh();
  stale_ = true;  // read again when the plan is used
  if (!plan_) return;
  stale_ = false;
  dnnl_backend::ScopedThreads one(1);
  for (Plan::Step& s : plan_->steps) {
    if (s.conv != nullptr) {
      const Matrix& w = s.conv->weight();
      const int oc = s.conv->out_channels(), ic = s.conv->in_channels(), k = s.conv->kernel();
      // mimic's (ic*k*k) x oc column-major weights are oneDNN's "oihw".
      memory user(memory::desc({oc, ic, k, k}, Dt::f32, Tag::oihw), dnnl_backend::Engine(), const_cast<float*>(w.data()));
      dnnl::reorder(user, s.weights).execute(dnnl_backend::Stream(), user, s.weights);
      std::copy(s.conv->bias().data(), s.conv->bias().data() + oc, static_cast<float*>(s.bias.get_data_handle()));
    } else if (s.kind == Plan::Step::kLinear) {
      if (s.sparse) {
        SetSparseWeights(s.linear->weight(), s.rows);
      } else {
        s.weight = s.linear->weight();
      }
      s.bias_row = s.linear->bias();
    }
  }
  dnnl_backend::Stream().wait();
}

const Tensor& Inference::Forward(const Tensor& input) {
  if (!tried_ && input.n == 1) MakePlan();
  if (!plan_ || input.n != 1 || input.shape != net_.input_shape()) {
    if (precision_ == Precision::kFp32) return net_.Forward(input);
    if (!bf16_) bf16_ = std::make_unique<Bf16Inference>(net_);  // reads the weights as they are now
    return bf16_->Forward(input);
  }
  if (stale_) Refresh();
  Plan& p = *plan_;
  dnnl_backend::ScopedThreads one(1);
  p.input.set_data_handle(const_cast<float*>(input.m.data()));
  dnnl::stream& stream = dnnl_backend::Stream();
  for (Plan::Step& s : p.steps) {
    switch (s.kind) {
      case Plan::Step::kPrimitive:
        s.primitive.execute(stream, s.args);
        break;
      case Plan::Step::kLinear: {
        stream.wait();
        const int in = s.linear->in_features(), out = s.linear->out_features();
        Eigen::Map<Eigen::RowVectorXf> y(s.y, out);
        if (s.sparse) {
          // Only the inputs that are not zero (after a ReLU about half): their weights are what
          // the layer reads from memory.
          if (s.x_half) {
            SparseProduct(s.rows, static_cast<const uint16_t*>(s.x), p.indices, p.values, s.y);
          } else {
            SparseProduct(s.rows, static_cast<const float*>(s.x), p.indices, p.values, s.y);
          }
        } else {
          const Eigen::Map<const Eigen::RowVectorXf> x(static_cast<const float*>(s.x), in);
          y.noalias() = x * s.weight;  // as Linear::Forward
        }
        y += s.bias_row.row(0);
        if (s.relu) y = y.cwiseMax(0.0f);
        break;
      }
      case Plan::Step::kFlatRelu: {
        Eigen::Map<Eigen::ArrayXf> y(s.y, s.size);
        y = y.max(0.0f);
        break;
      }
      case Plan::Step::kFlatTanh: {
        Eigen::Map<Eigen::ArrayXf> y(s.y, s.size);
        y = y.tanh();
        break;
      }
      case Plan::Step::kPool:
        stream.wait();
        if (s.pool.half) {
          Pool16Run<uint16_t>(s.pool, s.x, s.y);
        } else {
          Pool16Run<float>(s.pool, s.x, s.y);
        }
        break;
      case Plan::Step::kCopyOut: {
        const float* x = static_cast<const float*>(s.x);
        std::copy(x, x + s.size, p.out.m.data());
        break;
      }
    }
  }
  stream.wait();
  return p.out;
}

}  // namespace mimic::nn

#include "mimic/nn/inference.h"

#include <immintrin.h>

#include <algorithm>
#include <unordered_map>
#include <vector>

#include <oneapi/dnnl/dnnl.hpp>

#include "dnnl_backend.h"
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
// The rows are the layer's weights transposed (row i: input i's weights for every output, `out`
// floats apart). With AVX-512: the non-zero inputs' indices found 16 at a time (VPCOMPRESSD, no
// branch to mispredict on a ReLU's random zeros), then up to 128 outputs kept in registers while
// the rows stream by, the row four ahead prefetched. Either way each output sums its terms in
// input order.

#define MIMIC_AVX512 __attribute__((target("avx512f")))

// MIMIC_NN_ISA=avx2 stands for a CPU without AVX-512 (kernels.h): this code too then takes the
// path such a CPU would.
bool HasAvx512() { return __builtin_cpu_supports("avx512f") && ActiveKernels() != Kernels::kAvx2; }

MIMIC_AVX512 int NonZeros(const float* x, int n, int* idx) {
  int count = 0, i = 0;
  __m512i at = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i sixteen = _mm512_set1_epi32(16);
  for (; i + 16 <= n; i += 16, at = _mm512_add_epi32(at, sixteen)) {
    const __mmask16 m = _mm512_cmp_ps_mask(_mm512_loadu_ps(x + i), _mm512_setzero_ps(), _CMP_NEQ_UQ);
    _mm512_mask_compressstoreu_epi32(idx + count, m, at);
    count += __builtin_popcount(unsigned(m));
  }
  for (; i < n; ++i) {
    if (x[i] != 0.0f) idx[count++] = i;
  }
  return count;
}

// Outputs [0, 16 * (kVectors - 1) + popcount(last)) of y from rows starting at `w` (stride ld).
template <int kVectors>
MIMIC_AVX512 void SparseRows(const float* w, size_t ld, const int* idx, int count, const float* x, __mmask16 last,
                             float* y) {
  constexpr int kAhead = 4;
  __m512 acc[kVectors];
  for (int j = 0; j < kVectors; ++j) acc[j] = _mm512_setzero_ps();
  for (int k = 0; k < count; ++k) {
    const float* ahead = w + size_t(idx[std::min(k + kAhead, count - 1)]) * ld;
    for (int j = 0; j < kVectors; ++j) _mm_prefetch(reinterpret_cast<const char*>(ahead + 16 * j), _MM_HINT_T0);
    const float* row = w + size_t(idx[k]) * ld;
    const __m512 v = _mm512_set1_ps(x[idx[k]]);
    for (int j = 0; j + 1 < kVectors; ++j) acc[j] = _mm512_fmadd_ps(_mm512_loadu_ps(row + 16 * j), v, acc[j]);
    acc[kVectors - 1] = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(last, row + 16 * (kVectors - 1)), v, acc[kVectors - 1]);
  }
  for (int j = 0; j + 1 < kVectors; ++j) _mm512_storeu_ps(y + 16 * j, acc[j]);
  _mm512_mask_storeu_ps(y + 16 * (kVectors - 1), last, acc[kVectors - 1]);
}

MIMIC_AVX512 void SparseProduct512(const Matrix& rows, const float* x, int in, std::vector<int>& idx, float* y) {
  const int out = int(rows.rows());
  const int count = NonZeros(x, in, idx.data());
  for (int j0 = 0; j0 < out; j0 += 128) {
    const int width = std::min(128, out - j0), vectors = (width + 15) / 16;
    const int tail = width - 16 * (vectors - 1);
    const __mmask16 last = __mmask16(tail == 16 ? 0xffffu : (1u << tail) - 1u);
    const float* w = rows.data() + j0;
    switch (vectors) {
      case 1: SparseRows<1>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      case 2: SparseRows<2>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      case 3: SparseRows<3>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      case 4: SparseRows<4>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      case 5: SparseRows<5>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      case 6: SparseRows<6>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      case 7: SparseRows<7>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
      default: SparseRows<8>(w, size_t(out), idx.data(), count, x, last, y + j0); break;
    }
  }
}

// `rows`: out x in, column i = input i's weights.
void SparseProduct(const Matrix& rows, const float* x, int in, std::vector<int>& idx, float* y) {
  if (HasAvx512()) {
    SparseProduct512(rows, x, in, idx, y);
    return;
  }
  Eigen::Map<Eigen::VectorXf> acc(y, rows.rows());
  acc.setZero();
  for (int i = 0; i < in; ++i) {
    if (x[i] != 0.0f) acc.noalias() += x[i] * rows.col(i);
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
    enum Kind { kPrimitive, kLinear, kFlatRelu, kFlatTanh, kCopyOut } kind = kPrimitive;
    dnnl::primitive primitive;
    std::unordered_map<int, memory> args;
    // A convolution: its weights, reordered from mimic's by Refresh.
    const Conv2d* conv = nullptr;
    memory weights, bias;
    // A fully connected layer on flat features: x (in) -> y (out).
    const Linear* linear = nullptr;
    bool sparse = false, relu = false;
    Matrix weight, bias_row;  // copies; sparse: the weights transposed (column i: input i's)
    const float* x = nullptr;
    float* y = nullptr;
    int size = 0;  // elements of an elementwise step (on y)
  };
  std::vector<Step> steps;
  memory input;                        // the sample, mimic's layout (one sample: "n c h w")
  std::vector<std::vector<float>> flat;  // flat features between fully connected layers
  std::vector<memory> memories;          // activations in oneDNN's layouts
  std::vector<int> indices;              // a sparse product's non-zero inputs
  Tensor out;
};

namespace {

bool IsRelu(Network& net, size_t i) { return i < net.layer_count() && net.layer(i).Describe() == "relu"; }

}  // namespace

Inference::Inference(Network& net) : net_(net) {}

// Made at the first use: oneDNN's primitives are compiled then (milliseconds), not when a
// component is built (`mimic check` builds every component and runs none).
void Inference::MakePlan() {
  tried_ = true;
  Network& net = net_;
  if (!dnnl_backend::Enabled() || net.layer_count() == 0) return;
  // One thread: oneDNN fixes a primitive's thread count when it is made (omp_get_max_threads()).
  dnnl_backend::ScopedThreads one(1);
  if (dynamic_cast<const Conv2d*>(&net.layer(0)) == nullptr) return;  // convolutional networks only
  auto plan = std::make_unique<Plan>();
  Plan& p = *plan;
  dnnl::engine& engine = dnnl_backend::Engine();
  const Shape& in = net.input_shape();
  p.input = memory(memory::desc({1, in.c, in.h, in.w}, Dt::f32, Tag::nchw), engine, DNNL_MEMORY_NONE);
  p.flat.reserve(net.layer_count() + 1);  // pointers into them are kept
  memory cur = p.input;  // the current activation, in oneDNN's land ...
  float* flat = nullptr;  // ... or flat features (after Flatten or a fully connected layer)
  int flat_size = 0;
  // The activation `cur` in the layout `want`: a reorder step when they differ.
  auto staged = [&](const memory::desc& want) {
    if (want == cur.get_desc()) return cur;
    memory m(want, engine);
    Plan::Step s;
    s.primitive = dnnl::reorder(cur, m);
    s.args = {{DNNL_ARG_FROM, cur}, {DNNL_ARG_TO, m}};
    p.steps.push_back(std::move(s));
    p.memories.push_back(m);
    return m;
  };
  // Leaves oneDNN's land: the activation as plain "c h w" floats (mimic's flat order).
  auto to_flat = [&]() {
    const memory::desc d = cur.get_desc();
    const memory::dims dims = d.dims();
    int size = 1;
    for (const auto v : dims) size *= int(v);
    p.flat.emplace_back(size_t(size));
    memory plain(memory::desc(dims, Dt::f32, dims.size() == 4 ? Tag::nchw : Tag::nc), engine, p.flat.back().data());
    Plan::Step s;
    s.primitive = dnnl::reorder(cur, plain);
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
        if (flat != nullptr) return;  // a convolution after flat features: not planned
        const bool relu = IsRelu(net, i + 1);
        const int k = conv->kernel(), st = conv->stride(), pad = conv->padding();
        const dnnl::convolution_forward::desc d(
            dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
            memory::desc({1, is.c, is.h, is.w}, Dt::f32, Tag::any),
            memory::desc({os.c, is.c, k, k}, Dt::f32, Tag::any), memory::desc({os.c}, Dt::f32, Tag::x),
            memory::desc({1, os.c, os.h, os.w}, Dt::f32, Tag::any), {st, st}, {pad, pad}, {pad, pad});
        const dnnl::convolution_forward::primitive_desc pd(d, ReluAfter(relu), engine);
        const memory src = staged(pd.src_desc());
        Plan::Step s;
        s.conv = conv;
        s.weights = memory(pd.weights_desc(), engine);
        s.bias = memory(memory::desc({os.c}, Dt::f32, Tag::x), engine);
        memory dst(pd.dst_desc(), engine);
        s.primitive = dnnl::convolution_forward(pd);
        s.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, s.weights}, {DNNL_ARG_BIAS, s.bias}, {DNNL_ARG_DST, dst}};
        p.steps.push_back(std::move(s));
        p.memories.push_back(dst);
        cur = dst;
        if (relu) ++i;
      } else if (const auto* pool = dynamic_cast<const MaxPool2d*>(&layer)) {
        if (flat != nullptr) return;
        const int k = pool->window();
        const dnnl::pooling_forward::desc d(dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max,
                                            cur.get_desc(), memory::desc({1, os.c, os.h, os.w}, Dt::f32, Tag::any),
                                            {k, k}, {k, k}, {0, 0}, {0, 0});
        const dnnl::pooling_forward::primitive_desc pd(d, engine);
        const memory src = staged(pd.src_desc());
        memory dst(pd.dst_desc(), engine);
        Plan::Step s;
        s.primitive = dnnl::pooling_forward(pd);
        s.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, dst}};
        p.steps.push_back(std::move(s));
        p.memories.push_back(dst);
        cur = dst;
      } else if (layer.Describe() == "relu" || layer.Describe() == "tanh") {
        const bool relu = layer.Describe() == "relu";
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
          s.args = {{DNNL_ARG_SRC, cur}, {DNNL_ARG_DST, cur}};
        }
        p.steps.push_back(std::move(s));
      } else if (layer.Describe() == "flatten") {
        if (flat == nullptr) to_flat();
      } else if (const auto* linear = dynamic_cast<const Linear*>(&layer)) {
        if (flat == nullptr) to_flat();  // 1x1 maps: a fully connected layer without Flatten
        if (flat_size != linear->in_features()) return;
        Plan::Step s;
        s.kind = Plan::Step::kLinear;
        s.linear = linear;
        s.sparse = Sparse(linear->in_features(), linear->out_features());
        p.indices.resize(std::max(p.indices.size(), size_t(linear->in_features())));
        s.relu = IsRelu(net, i + 1);
        s.x = flat;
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
    p.out.Resize(1, net.output_shape());
    if (flat == nullptr) {
      // The output in oneDNN's land: to mimic's layout (one sample: "n c h w") in `out`.
      const memory::dims dims = cur.get_desc().dims();
      memory plain(memory::desc(dims, Dt::f32, Tag::nchw), engine, p.out.m.data());
      Plan::Step s;
      s.primitive = dnnl::reorder(cur, plain);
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

void Inference::Refresh() {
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
        s.weight = s.linear->weight().transpose();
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
  if (!plan_ || input.n != 1 || input.shape != net_.input_shape()) return net_.Forward(input);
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
        const Eigen::Map<const Eigen::RowVectorXf> x(s.x, in);
        if (s.sparse) {
          // Only the inputs that are not zero (after a ReLU about half): their weights are what
          // the layer reads from memory.
          SparseProduct(s.weight, s.x, in, p.indices, s.y);
        } else {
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
      case Plan::Step::kCopyOut:
        std::copy(s.x, s.x + s.size, p.out.m.data());
        break;
    }
  }
  stream.wait();
  return p.out;
}

}  // namespace mimic::nn

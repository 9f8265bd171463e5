#include "dnnl_backend.h"

#include <cstdlib>
#include <string>

#include <omp.h>

#include "layouts.h"
#include "mimic/error.h"

namespace mimic::nn {

namespace {

struct Choice {
  Kernels kernels = Kernels::kEigen;
  std::string asked;  // MIMIC_NN_ISA, or empty
  dnnl::cpu_isa isa = dnnl::cpu_isa::all;
};

const char* IsaName(dnnl::cpu_isa isa) {
  switch (isa) {
    case dnnl::cpu_isa::avx512_core_amx: return "avx512_core_amx";
    case dnnl::cpu_isa::avx512_core_bf16: return "avx512_core_bf16";
    case dnnl::cpu_isa::avx512_core_vnni: return "avx512_core_vnni";
    case dnnl::cpu_isa::avx512_core: return "avx512_core";
    case dnnl::cpu_isa::avx2_vnni: return "avx2_vnni";
    case dnnl::cpu_isa::avx2: return "avx2";
    case dnnl::cpu_isa::avx: return "avx";
    case dnnl::cpu_isa::sse41: return "sse41";
    default: return "other";
  }
}

// Chosen once: oneDNN's limit can only be set before its first primitive.
const Choice& TheChoice() {
  static const Choice choice = [] {
    Choice c;
    // oneDNN marks every primitive's run for Intel's profilers (ITT), 2% of a DDPG update; off
    // unless the user asked for it. Read by oneDNN at its first primitive, which is after this.
    setenv("ONEDNN_ITT_TASK_LEVEL", "0", 0);
    const char* env = std::getenv("MIMIC_NN_ISA");
    c.asked = env != nullptr ? env : "";
    if (c.asked == "eigen") return c;
    dnnl::cpu_isa limit = dnnl::cpu_isa::all;
    if (c.asked == "avx2") {
      limit = dnnl::cpu_isa::avx2;
    } else if (c.asked == "avx512") {
      limit = dnnl::cpu_isa::avx512_core_bf16;  // AVX-512 with BF16 and VNNI: AMD Zen 4's set
    } else if (c.asked == "amx") {
      limit = dnnl::cpu_isa::avx512_core_amx;
    } else if (!c.asked.empty()) {
      throw Error("MIMIC_NN_ISA='" + c.asked + "': expected eigen, avx2, avx512 or amx (or unset: the best this CPU has)");
    }
    if (limit != dnnl::cpu_isa::all && dnnl::set_max_cpu_isa(limit) != dnnl::status::success) {
      throw Error("MIMIC_NN_ISA='" + c.asked + "': oneDNN refused the limit (a primitive was made before)");
    }
    c.isa = dnnl::get_effective_cpu_isa();
    switch (c.isa) {
      case dnnl::cpu_isa::avx512_core_amx: c.kernels = Kernels::kAmx; break;
      case dnnl::cpu_isa::avx512_core_bf16:
      case dnnl::cpu_isa::avx512_core_vnni:
      case dnnl::cpu_isa::avx512_core: c.kernels = Kernels::kAvx512; break;
      default: c.kernels = Kernels::kAvx2; break;  // AVX2 or below: oneDNN's best for this CPU
    }
    return c;
  }();
  return choice;
}

}  // namespace

Kernels ActiveKernels() { return TheChoice().kernels; }

const char* KernelsName(Kernels k) {
  switch (k) {
    case Kernels::kEigen: return "eigen";
    case Kernels::kAvx2: return "avx2";
    case Kernels::kAvx512: return "avx512";
    case Kernels::kAmx: return "amx";
  }
  return "?";
}

std::string KernelsDescription() {
  const Choice& c = TheChoice();
  std::string d = std::string(KernelsName(c.kernels)) + " (MIMIC_NN_ISA " +
                  (c.asked.empty() ? std::string("unset") : "'" + c.asked + "'");
  const dnnl_version_t* v = dnnl_version();
  d += "; oneDNN " + std::to_string(v->major) + "." + std::to_string(v->minor) + "." + std::to_string(v->patch);
  if (c.kernels != Kernels::kEigen) d += std::string(", ") + IsaName(c.isa);
  return d + ")";
}

namespace dnnl_backend {

using dnnl::memory;
using Tag = dnnl::memory::format_tag;
using Dt = dnnl::memory::data_type;

bool Enabled() { return ActiveKernels() != Kernels::kEigen; }

bool Bf16Products() {
  const Choice& c = TheChoice();
  return c.isa == dnnl::cpu_isa::avx512_core_bf16 || c.isa == dnnl::cpu_isa::avx512_core_amx;
}

dnnl::engine& Engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

dnnl::stream& Stream() {
  static dnnl::stream stream(Engine());
  return stream;
}

ScopedThreads::ScopedThreads(int threads) : previous_(omp_get_max_threads()) {
  if (threads != previous_) omp_set_num_threads(threads);
}

ScopedThreads::~ScopedThreads() {
  if (omp_get_max_threads() != previous_) omp_set_num_threads(previous_);
}

namespace {

// mimic's activation layout as a oneDNN descriptor: dims (n, c, h, w), channel planes of the whole
// batch contiguous.
memory::desc ActivationDesc(int n, int c, int h, int w) {
  const memory::dim hw = memory::dim(h) * w;
  return memory::desc({n, c, h, w}, Dt::f32, memory::dims{hw, hw * n, w, 1});
}

// A memory in the layout `want`, fed from (or feeding) a user memory in `user` through a
// reorder when the two differ.
struct Staged {
  memory user, inner;
  dnnl::reorder to_inner, to_user;
  bool same = true;
  // mimic's activation layout to "n h w c" or "n C h w 16c" by layouts.h instead of the reorder.
  enum Fast { kNone, kFp32, kBf16 } fast = kNone;
  layouts::Geometry geo{};
  int threads = 1;  // the conversions' (the primitive's)
  void Make(const memory::desc& user_desc, const memory::desc& want, bool in, bool out,
            const dnnl::primitive_attr& out_attr = dnnl::primitive_attr(), int conversion_threads = 1) {
    threads = conversion_threads;
    user = memory(user_desc, Engine(), DNNL_MEMORY_NONE);
    same = user_desc == want;
    if (same) return;
    inner = memory(want, Engine());
    if (in) to_inner = dnnl::reorder(user, inner);
    if (out) to_user = dnnl::reorder(dnnl::reorder::primitive_desc(inner, user, out_attr));
  }
  // For an activation of (n, c, h, w): use layouts.h when `want` is one of its layouts.
  void Activation(int n, int c, int h, int w) {
    if (same || !layouts::Available() || c % 16 != 0) return;
    const memory::desc want = inner.get_desc();
    for (const Dt dt : {Dt::f32, Dt::bf16}) {
      // "n h w c", then "n C h w 16c" (for c = 16 the same bytes, but another descriptor: both
      // are tried, else a 16-channel layer's output went through oneDNN's generic reorder).
      for (const bool blocked : {false, true}) {
        const int g = blocked ? 16 : c;
        const memory::desc grouped({n, c, h, w}, dt, blocked ? Tag::aBcd16b : Tag::acdb);
        if (want == grouped) {
          fast = dt == Dt::f32 ? kFp32 : kBf16;
          geo = {n, c, h * w, g};
          return;
        }
      }
    }
  }
  // The memory the primitive uses, after filling it from `data`.
  // Conversions share the batch's samples among the primitive's threads (layouts.h: only when
  // the batch is large); they were a serial 13% of a training step, which two threads cannot
  // halve while it stays serial.
  memory& In(const float* data) {
    user.set_data_handle(const_cast<float*>(data));
    if (same) return user;
    ScopedThreads t(threads);
    if (fast == kFp32) {
      layouts::ToGrouped(geo, data, static_cast<float*>(inner.get_data_handle()), threads);
    } else if (fast == kBf16) {
      layouts::ToGroupedBf16(geo, data, static_cast<uint16_t*>(inner.get_data_handle()), threads);
    } else {
      to_inner.execute(Stream(), user, inner);
    }
    return inner;
  }
  // The memory the primitive writes, for `data` to receive it (Out, then Done).
  memory& Out(float* data) {
    user.set_data_handle(data);
    return same ? user : inner;
  }
  void Done() {
    if (same) return;
    ScopedThreads t(threads);
    if (fast == kFp32) {
      Stream().wait();
      layouts::FromGrouped(geo, static_cast<const float*>(inner.get_data_handle()), static_cast<float*>(user.get_data_handle()),
                           threads);
    } else {
      to_user.execute(Stream(), inner, user);
    }
  }
};

}  // namespace

struct Convolution::Plan {
  int n = 0, threads = 0;
  bool bf16 = false;
  Fuse fuse = Fuse::kNone;
  bool fusable = false;          // Forward can do `fuse` (dst in a layouts.h layout, even sizes)
  int ow = 0;                    // the convolution's output width
  layouts::Geometry pooled_geo{};  // the pool's output, in the dst's grouping
  std::vector<float> pooled, pooled_grad;
  std::vector<uint8_t> arg;      // per pooled element: the winning tap, or 4 (layouts.h)
  memory fused_diff_dst;         // the gradient of the convolution's output, in the dst's layout
  dnnl::reorder to_data_diff_dst, to_weights_diff_dst;  // when backward wants other layouts
  memory data_diff_dst_mem, weights_diff_dst_mem;
  dnnl::reorder diff_weights_write;  // diff_weights' reorder to mimic's without the sum
  memory src_handed;             // the input handed over in the kernels' layout (Forward's `src`)
  bool src_was_handed = false;   // by the last Forward
  bool grad_in_blocked = false;  // the last Backward left grad_in in diff_src.inner
  Shape in;
  dnnl::convolution_forward::primitive_desc fwd_pd;
  dnnl::convolution_forward fwd;
  Staged src, weights, dst;
  memory bias;
  bool backward_made = false;
  dnnl::convolution_backward_data bwd_data;
  dnnl::convolution_backward_weights bwd_weights;
  Staged data_diff_dst, data_weights, diff_src;        // backward data
  Staged weights_src, weights_diff_dst, diff_weights;  // backward weights (diff_weights adds)
  memory diff_bias;
  std::vector<float> diff_bias_values;
  // The input of the last Forward, already in the layout backward-weights reads when the two
  // layouts are the same (Backward's `in` is the tensor of the matching Forward).
  const float* forward_src = nullptr;
  bool reuse_src = false, share_diff_dst = false;
  memory::desc src_user, dst_user, weights_user;
};

Convolution::Convolution(int in_c, int out_c, int k, int stride, int pad)
    : in_c_(in_c), out_c_(out_c), k_(k), stride_(stride), pad_(pad) {}

Convolution::~Convolution() = default;

Convolution::Plan& Convolution::PlanFor(int n, const Shape& in, int threads, Fuse fuse) {
  // A pool's plan differs from a ReLU's only after the primitive (the same post-op).
  const bool relu = fuse != Fuse::kNone;
  for (auto& p : plans_) {
    if (p->n == n && p->in == in && p->threads == threads && p->bf16 == bf16_ && p->fuse == fuse) return *p;
  }
  if (plans_.size() >= 6) plans_.erase(plans_.begin());  // batch sizes come and go (validation)
  auto p = std::make_unique<Plan>();
  p->n = n;
  p->in = in;
  p->threads = threads;
  p->bf16 = bf16_;
  p->fuse = fuse;
  const Dt op = bf16_ ? Dt::bf16 : Dt::f32;  // the operands; sums, outputs and gradients stay f32
  const int oh = (in.h + 2 * pad_ - k_) / stride_ + 1, ow = (in.w + 2 * pad_ - k_) / stride_ + 1;
  p->src_user = ActivationDesc(n, in_c_, in.h, in.w);
  p->dst_user = ActivationDesc(n, out_c_, oh, ow);
  p->weights_user = memory::desc({out_c_, in_c_, k_, k_}, Dt::f32, Tag::oihw);
  const memory::desc bias_desc({out_c_}, Dt::f32, Tag::x);
  const memory::desc src_any({n, in_c_, in.h, in.w}, op, Tag::any);
  const memory::desc dst_any({n, out_c_, oh, ow}, Dt::f32, Tag::any);
  const memory::desc weights_any({out_c_, in_c_, k_, k_}, op, Tag::any);
  const dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_training, dnnl::algorithm::convolution_direct,
                                          src_any, weights_any, bias_desc, dst_any, {stride_, stride_},
                                          {pad_, pad_}, {pad_, pad_});
  dnnl::primitive_attr attr;
  if (relu) {
    dnnl::post_ops ops;
    ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
    attr.set_post_ops(ops);
  }
  p->fwd_pd = dnnl::convolution_forward::primitive_desc(d, attr, Engine());
  p->fwd = dnnl::convolution_forward(p->fwd_pd);
  p->src.Make(p->src_user, p->fwd_pd.src_desc(), true, false, {}, threads);
  p->src.Activation(n, in_c_, in.h, in.w);
  p->weights.Make(p->weights_user, p->fwd_pd.weights_desc(), true, false, {}, threads);
  p->dst.Make(p->dst_user, p->fwd_pd.dst_desc(), false, true, {}, threads);
  p->dst.Activation(n, out_c_, oh, ow);
  p->bias = memory(bias_desc, Engine(), DNNL_MEMORY_NONE);
  p->src_handed = memory(p->fwd_pd.src_desc(), Engine(), DNNL_MEMORY_NONE);
  p->ow = ow;
  if (fuse == Fuse::kRelu) {
    p->fusable = p->dst.fast == Staged::kFp32;
  } else if (fuse == Fuse::kReluPool) {
    p->fusable = p->dst.fast == Staged::kFp32 && oh % 2 == 0 && ow % 2 == 0;
    if (p->fusable) {
      p->pooled_geo = {n, out_c_, (oh / 2) * (ow / 2), p->dst.geo.g};
      const size_t pooled = size_t(n) * out_c_ * size_t(p->pooled_geo.hw);
      p->pooled.resize(pooled);
      p->pooled_grad.resize(pooled);
      p->arg.resize(pooled);
    }
  }
  plans_.push_back(std::move(p));
  return *plans_.back();
}

void Convolution::MakeBackward(Plan& p) {
  const int oh = (p.in.h + 2 * pad_ - k_) / stride_ + 1, ow = (p.in.w + 2 * pad_ - k_) / stride_ + 1;
  const Dt op = p.bf16 ? Dt::bf16 : Dt::f32;
  const memory::desc src_any({p.n, in_c_, p.in.h, p.in.w}, op, Tag::any);
  const memory::desc diff_src_any({p.n, in_c_, p.in.h, p.in.w}, Dt::f32, Tag::any);
  const memory::desc diff_dst_any({p.n, out_c_, oh, ow}, op, Tag::any);
  const memory::desc weights_any({out_c_, in_c_, k_, k_}, op, Tag::any);
  const memory::desc diff_weights_any({out_c_, in_c_, k_, k_}, Dt::f32, Tag::any);
  const memory::desc bias_desc({out_c_}, Dt::f32, Tag::x);
  const dnnl::convolution_backward_data::desc dd(dnnl::algorithm::convolution_direct, diff_src_any, weights_any,
                                                 diff_dst_any, {stride_, stride_}, {pad_, pad_}, {pad_, pad_});
  const dnnl::convolution_backward_data::primitive_desc data_pd(dd, Engine(), p.fwd_pd);
  p.bwd_data = dnnl::convolution_backward_data(data_pd);
  p.data_diff_dst.Make(p.dst_user, data_pd.diff_dst_desc(), true, false, {}, p.threads);
  p.data_diff_dst.Activation(p.n, out_c_, oh, ow);
  p.data_weights.Make(p.weights_user, data_pd.weights_desc(), true, false, {}, p.threads);
  p.diff_src.Make(p.src_user, data_pd.diff_src_desc(), false, true, {}, p.threads);
  p.diff_src.Activation(p.n, in_c_, p.in.h, p.in.w);
  const dnnl::convolution_backward_weights::desc wd(dnnl::algorithm::convolution_direct, src_any,
                                                    diff_weights_any, bias_desc, diff_dst_any, {stride_, stride_}, {pad_, pad_},
                                                    {pad_, pad_});
  const dnnl::convolution_backward_weights::primitive_desc weights_pd(wd, Engine(), p.fwd_pd);
  p.bwd_weights = dnnl::convolution_backward_weights(weights_pd);
  p.weights_src.Make(p.src_user, weights_pd.src_desc(), true, false, {}, p.threads);
  p.weights_src.Activation(p.n, in_c_, p.in.h, p.in.w);
  p.weights_diff_dst.Make(p.dst_user, weights_pd.diff_dst_desc(), true, false, {}, p.threads);
  p.weights_diff_dst.Activation(p.n, out_c_, oh, ow);
  p.reuse_src = weights_pd.src_desc() == p.fwd_pd.src_desc() && !p.src.same;
  p.share_diff_dst = weights_pd.diff_dst_desc() == data_pd.diff_dst_desc() && !p.data_diff_dst.same;
  // The gradient is added to mimic's (Backward accumulates): a reorder with a sum post-op.
  dnnl::post_ops sum;
  sum.append_sum(1.0f);
  dnnl::primitive_attr add;
  add.set_post_ops(sum);
  p.diff_weights.Make(p.weights_user, weights_pd.diff_weights_desc(), false, true, add, p.threads);
  if (!p.diff_weights.same) p.diff_weights_write = dnnl::reorder(p.diff_weights.inner, p.diff_weights.user);
  if (p.fusable) {
    // The ReLU's (and pool's) backward write the output's gradient in the forward dst's layout;
    // reordered when a backward primitive wants another (bf16 operands).
    const memory::desc dst = p.fwd_pd.dst_desc();
    p.fused_diff_dst = memory(dst, Engine());
    p.data_diff_dst_mem = p.fused_diff_dst;
    p.weights_diff_dst_mem = p.fused_diff_dst;
    if (data_pd.diff_dst_desc() != dst) {
      p.data_diff_dst_mem = memory(data_pd.diff_dst_desc(), Engine());
      p.to_data_diff_dst = dnnl::reorder(p.fused_diff_dst, p.data_diff_dst_mem);
    }
    if (weights_pd.diff_dst_desc() != dst) {
      p.weights_diff_dst_mem = weights_pd.diff_dst_desc() == data_pd.diff_dst_desc() ? p.data_diff_dst_mem
                                                                                     : memory(weights_pd.diff_dst_desc(), Engine());
      if (weights_pd.diff_dst_desc() != data_pd.diff_dst_desc()) {
        p.to_weights_diff_dst = dnnl::reorder(p.fused_diff_dst, p.weights_diff_dst_mem);
      }
    }
  }
  p.diff_bias_values.assign(size_t(out_c_), 0.0f);
  p.diff_bias = memory(weights_pd.diff_bias_desc(), Engine(), p.diff_bias_values.data());
  p.backward_made = true;
}

bool Convolution::CanFuse(int n, const Shape& in, int threads, Fuse fuse) {
  if (fuse == Fuse::kNone) return true;
  ScopedThreads t(threads);
  return PlanFor(n, in, threads, fuse).fusable;
}

namespace {
bool SameGeometry(const layouts::Geometry& a, const layouts::Geometry& b) {
  return a.n == b.n && a.c == b.c && a.hw == b.hw && a.g == b.g;
}
}  // namespace

bool Convolution::Forward(const Tensor& in, const Matrix& weight, const Matrix& bias, Tensor& out, int threads,
                          Fuse fuse, const Blocked* src, bool defer_out) {
  ScopedThreads t(threads);
  Plan& p = PlanFor(in.n, in.shape, threads, fuse);
  last_ = &p;
  if (fuse != Fuse::kNone && !p.fusable) throw Error("mimic::nn: Convolution::Forward cannot fuse here (CanFuse)");
  const bool take = src != nullptr;
  p.src_was_handed = take;
  if (take) p.src_handed.set_data_handle(const_cast<float*>(src->data));
  p.bias.set_data_handle(const_cast<float*>(bias.data()));
  p.forward_src = in.m.data();
  p.fwd.execute(Stream(), {{DNNL_ARG_SRC, take ? p.src_handed : p.src.In(in.m.data())},
                           {DNNL_ARG_WEIGHTS, p.weights.In(weight.data())},
                           {DNNL_ARG_BIAS, p.bias},
                           {DNNL_ARG_DST, p.dst.Out(fuse == Fuse::kReluPool ? nullptr : out.m.data())}});
  if (fuse == Fuse::kReluPool) {
    Stream().wait();
    layouts::MaxPool2Grouped(p.dst.geo, p.ow, static_cast<const float*>(p.dst.inner.get_data_handle()), p.pooled.data(),
                             p.arg.data(), threads);
    if (!defer_out) layouts::FromGrouped(p.pooled_geo, p.pooled.data(), out.m.data(), threads);
    return take;
  }
  p.dst.Done();
  Stream().wait();
  return take;
}

bool Convolution::TakesInput(int n, const Shape& in, int threads, Fuse fuse, const Blocked& src) {
  ScopedThreads t(threads);
  Plan& p = PlanFor(n, in, threads, fuse);
  if (src.data == nullptr || p.src.fast != Staged::kFp32 || !SameGeometry(src.geo, p.src.geo)) return false;
  if (!p.backward_made) MakeBackward(p);
  return p.reuse_src;  // backward-weights reads the same layout: `in` is never needed
}

Convolution::Blocked Convolution::PooledOutput() const {
  if (last_ == nullptr || last_->fuse != Fuse::kReluPool) return {};
  return {last_->pooled.data(), last_->pooled_geo};
}

void Convolution::FinishOutput(Tensor& out) {
  ScopedThreads t(last_->threads);
  layouts::FromGrouped(last_->pooled_geo, last_->pooled.data(), out.m.data(), last_->threads);
}

Convolution::Blocked Convolution::InputGradient() const {
  if (last_ == nullptr || !last_->grad_in_blocked) return {};
  return {static_cast<const float*>(last_->diff_src.inner.get_data_handle()), last_->diff_src.geo};
}

bool Convolution::Backward(const Tensor& in, const Matrix& weight, const Tensor& grad_out, Matrix& weight_grad,
                           Matrix& bias_grad, Tensor* grad_in, int threads, bool accumulate, Fuse fuse,
                           const Blocked* grad_out_blocked, const layouts::Geometry* blocked_grad_in) {
  ScopedThreads t(threads);
  Plan& p = PlanFor(in.n, in.shape, threads, fuse);
  last_ = &p;
  p.grad_in_blocked = false;
  if (!p.backward_made) MakeBackward(p);
  const bool data = grad_in != nullptr;
  memory* diff_dst_for_data = nullptr;
  memory* diff_dst_for_weights = nullptr;
  if (fuse != Fuse::kNone) {
    // The ReLU's (and pool's) backward, into the forward dst's layout.
    float* dd = static_cast<float*>(p.fused_diff_dst.get_data_handle());
    if (fuse == Fuse::kReluPool) {
      const float* pooled_grad = p.pooled_grad.data();
      if (grad_out_blocked != nullptr && SameGeometry(grad_out_blocked->geo, p.pooled_geo)) {
        pooled_grad = grad_out_blocked->data;
      } else {
        layouts::ToGrouped(p.pooled_geo, grad_out.m.data(), p.pooled_grad.data(), threads);
      }
      layouts::MaxPool2GroupedBackward(p.dst.geo, p.ow, pooled_grad, p.arg.data(), dd, threads);
    } else {
      layouts::ToGrouped(p.dst.geo, grad_out.m.data(), dd, threads);
      layouts::MaskNonPositive(int64_t(p.dst.geo.n) * p.dst.geo.c * p.dst.geo.hw,
                               static_cast<const float*>(p.dst.inner.get_data_handle()), dd, threads);
    }
    if (p.to_data_diff_dst) p.to_data_diff_dst.execute(Stream(), p.fused_diff_dst, p.data_diff_dst_mem);
    if (p.to_weights_diff_dst) p.to_weights_diff_dst.execute(Stream(), p.fused_diff_dst, p.weights_diff_dst_mem);
    diff_dst_for_data = &p.data_diff_dst_mem;
    diff_dst_for_weights = &p.weights_diff_dst_mem;
  } else {
    if (data) diff_dst_for_data = &p.data_diff_dst.In(grad_out.m.data());
  }
  if (weight_grad.size() > 0) {
    if (p.src_was_handed && p.forward_src != in.m.data()) {
      throw Error("mimic::nn: Convolution::Backward of another input than its Forward's (handed over)");
    }
    memory& src = p.reuse_src && p.forward_src == in.m.data() ? (p.src_was_handed ? p.src_handed : p.src.inner)
                                                              : p.weights_src.In(in.m.data());
    memory& diff_dst = diff_dst_for_weights != nullptr ? *diff_dst_for_weights
                       : data && p.share_diff_dst      ? *diff_dst_for_data
                                                       : p.weights_diff_dst.In(grad_out.m.data());
    memory& diff_weights = p.diff_weights.Out(weight_grad.data());
    // oneDNN writes the gradient and mimic adds it: through the reorder's sum, or a copy.
    std::vector<float> before;
    if (p.diff_weights.same && accumulate) before.assign(weight_grad.data(), weight_grad.data() + weight_grad.size());
    p.bwd_weights.execute(Stream(), {{DNNL_ARG_SRC, src},
                                     {DNNL_ARG_DIFF_DST, diff_dst},
                                     {DNNL_ARG_DIFF_WEIGHTS, diff_weights},
                                     {DNNL_ARG_DIFF_BIAS, p.diff_bias}});
    if (accumulate) {
      p.diff_weights.Done();
    } else if (!p.diff_weights.same) {
      p.diff_weights_write.execute(Stream(), p.diff_weights.inner, p.diff_weights.user);
    }
    Stream().wait();
    for (size_t i = 0; i < before.size(); ++i) weight_grad.data()[i] += before[i];
    for (int c = 0; c < out_c_; ++c) {
      bias_grad(0, c) = accumulate ? bias_grad(0, c) + p.diff_bias_values[size_t(c)] : p.diff_bias_values[size_t(c)];
    }
  }
  if (data) {
    p.bwd_data.execute(Stream(), {{DNNL_ARG_DIFF_DST, *diff_dst_for_data},
                                  {DNNL_ARG_WEIGHTS, p.data_weights.In(weight.data())},
                                  {DNNL_ARG_DIFF_SRC, p.diff_src.Out(grad_in->m.data())}});
    if (blocked_grad_in != nullptr && p.diff_src.fast == Staged::kFp32 && SameGeometry(*blocked_grad_in, p.diff_src.geo)) {
      p.grad_in_blocked = true;  // the previous convolution reads diff_src.inner (InputGradient)
    } else {
      p.diff_src.Done();
    }
    Stream().wait();
  }
  return p.grad_in_blocked;
}

struct Bf16Layer::Plan {
  int n = 0;
  Shape in;
  uint64_t version = 0;  // of the weights in `weights`
  dnnl::primitive run;
  Staged src, dst;
  memory weights, bias;
};

Bf16Layer::Bf16Layer(int in_c, int out_c, int k, int stride, int pad)
    : in_c_(in_c), out_c_(out_c), k_(k), stride_(stride), pad_(pad) {}

Bf16Layer::~Bf16Layer() = default;

void Bf16Layer::SetWeights(const Matrix& weight, const Matrix& bias) {
  weight_ = weight;
  bias_ = bias;
  ++version_;
}

Bf16Layer::Plan& Bf16Layer::PlanFor(int n, const Shape& in) {
  Plan* found = nullptr;
  for (auto& p : plans_) {
    if (p->n == n && p->in == in) found = p.get();
  }
  if (found == nullptr) {
    if (plans_.size() >= 4) plans_.erase(plans_.begin());
    auto p = std::make_unique<Plan>();
    p->n = n;
    p->in = in;
    memory::desc weights_want;
    if (k_ > 0) {
      const int oh = (in.h + 2 * pad_ - k_) / stride_ + 1, ow = (in.w + 2 * pad_ - k_) / stride_ + 1;
      const dnnl::convolution_forward::desc d(
          dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
          memory::desc({n, in_c_, in.h, in.w}, Dt::bf16, Tag::any), memory::desc({out_c_, in_c_, k_, k_}, Dt::bf16, Tag::any),
          memory::desc({out_c_}, Dt::f32, Tag::x), memory::desc({n, out_c_, oh, ow}, Dt::f32, Tag::any),
          {stride_, stride_}, {pad_, pad_}, {pad_, pad_});
      const dnnl::convolution_forward::primitive_desc pd(d, Engine());
      p->run = dnnl::convolution_forward(pd);
      p->src.Make(ActivationDesc(n, in_c_, in.h, in.w), pd.src_desc(), true, false);
      p->src.Activation(n, in_c_, in.h, in.w);
      p->dst.Make(ActivationDesc(n, out_c_, oh, ow), pd.dst_desc(), false, true);
      p->dst.Activation(n, out_c_, oh, ow);
      weights_want = pd.weights_desc();
      p->bias = memory(memory::desc({out_c_}, Dt::f32, Tag::x), Engine());
    } else {
      // mimic's n x features column-major matrices: dims (n, features), strides (1, n). The
      // weights (in x out, column-major) are oneDNN's (out, in) "oi".
      const dnnl::inner_product_forward::desc d(
          dnnl::prop_kind::forward_inference, memory::desc({n, in_c_}, Dt::bf16, Tag::any),
          memory::desc({out_c_, in_c_}, Dt::bf16, Tag::any), memory::desc({out_c_}, Dt::f32, Tag::x),
          memory::desc({n, out_c_}, Dt::f32, Tag::any));
      const dnnl::inner_product_forward::primitive_desc pd(d, Engine());
      p->run = dnnl::inner_product_forward(pd);
      p->src.Make(memory::desc({n, in_c_}, Dt::f32, memory::dims{1, n}), pd.src_desc(), true, false);
      p->dst.Make(memory::desc({n, out_c_}, Dt::f32, memory::dims{1, n}), pd.dst_desc(), false, true);
      weights_want = pd.weights_desc();
      p->bias = memory(memory::desc({out_c_}, Dt::f32, Tag::x), Engine());
    }
    p->weights = memory(weights_want, Engine());
    plans_.push_back(std::move(p));
    found = plans_.back().get();
  }
  Plan& p = *found;
  if (p.version != version_) {
    memory::desc user = k_ > 0 ? memory::desc({out_c_, in_c_, k_, k_}, Dt::f32, Tag::oihw)
                               : memory::desc({out_c_, in_c_}, Dt::f32, Tag::oi);
    memory from(user, Engine(), weight_.data());
    dnnl::reorder(from, p.weights).execute(Stream(), from, p.weights);
    std::copy(bias_.data(), bias_.data() + out_c_, static_cast<float*>(p.bias.get_data_handle()));
    Stream().wait();
    p.version = version_;
  }
  return p;
}

void Bf16Layer::Forward(const Tensor& in, Tensor& out) {
  ScopedThreads t(1);
  Plan& p = PlanFor(in.n, in.shape);
  p.run.execute(Stream(), {{DNNL_ARG_SRC, p.src.In(in.m.data())},
                           {DNNL_ARG_WEIGHTS, p.weights},
                           {DNNL_ARG_BIAS, p.bias},
                           {DNNL_ARG_DST, p.dst.Out(out.m.data())}});
  p.dst.Done();
  Stream().wait();
}

void Sgemm(char transa, char transb, int m, int n, int k, float alpha, const float* a, int lda, const float* b,
           int ldb, float beta, float* c, int ldc, int threads) {
  ScopedThreads t(threads);
  if (dnnl::sgemm(transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc) != dnnl::status::success) {
    throw Error("mimic::nn: oneDNN's sgemm failed");
  }
}

}  // namespace dnnl_backend
}  // namespace mimic::nn

#include "bodyslam/models/cyclevo/winograd_conv.h"

#include <ATen/Parallel.h>

#include <atomic>
#include <cstdlib>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <oneapi/dnnl/dnnl.hpp>
#include <tuple>

#include "bodyslam/core/log.h"
#include "bodyslam/models/cyclevo/fast_layers.h"

// oneDNN is the library LibTorch itself runs its CPU convolutions with (Debian's libdnnl2, the
// same shared object): this file only asks it for another algorithm. Buffers are torch tensors
// (LibTorch's allocator); each primitive takes its scratchpad from the caller (user mode), so
// concurrent calls from several threads do not share one.

namespace bodyslam::cyclevo {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;
using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

std::atomic<bool> g_enabled{true};

dnnl::engine& Engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

dnnl::stream& Stream() {
  thread_local dnnl::stream stream(Engine());
  return stream;
}

dnnl::primitive_attr UserScratchpad() {
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  return attr;
}

// A float tensor with room for `desc` (oneDNN's layouts may pad channels to a block).
torch::Tensor Buffer(const memory::desc& desc) {
  return torch::empty({static_cast<int64_t>((desc.get_size() + 3) / 4)}, torch::kFloat);
}

memory Mem(const memory::desc& desc, const torch::Tensor& t) {
  return memory(desc, Engine(), t.data_ptr());
}

dnnl::reorder Reorder(const memory::desc& from, const memory::desc& to) {
  return dnnl::reorder(dnnl::reorder::primitive_desc(Engine(), from, Engine(), to));
}

// Runs a reorder (its execute takes non-const references; memory objects are handles).
void Copy(const dnnl::reorder& reorder, memory from, memory to) {
  reorder.execute(Stream(), from, to);
}

struct Shape {
  int64_t n, c, h, w, k, pad;
  bool bias;
  // OpenMP threads the primitives are built for: oneDNN sizes their scratchpads and work split by
  // it, so a plan is only reused at the same count (runtime.threads may differ between calls).
  int threads;
  int64_t out_h() const { return h + 2 * pad - 2; }
  int64_t out_w() const { return w + 2 * pad - 2; }
  bool operator<(const Shape& o) const {
    return std::tie(n, c, h, w, k, pad, bias, threads) <
           std::tie(o.n, o.c, o.h, o.w, o.k, o.pad, o.bias, o.threads);
  }
};

// The primitives of one convolution shape, built once and kept for the process (a network has a
// few dozen shapes). The backward ones are built on the first backward.
struct Plan {
  Shape shape;
  memory::desc x_plain, w_plain, b_plain, y_plain;
  dnnl::convolution_forward::desc fwd_desc;
  dnnl::convolution_forward::primitive_desc fwd_pd;
  dnnl::convolution_forward fwd;
  dnnl::reorder x_in, w_in, y_out;

  std::once_flag backward_once;
  dnnl::convolution_backward_data::primitive_desc bd_pd;
  dnnl::convolution_backward_data bd;
  dnnl::convolution_backward_weights::primitive_desc bw_pd;
  dnnl::convolution_backward_weights bw;
  dnnl::reorder gy_in, gx_out, gw_out;
  bool bd_same_w = true, bw_same_gy = true, bw_same_x = true;
  dnnl::reorder w_in_bd, gy_in_bw, x_to_bw;  // only where the layouts differ

  Plan(const Shape& s, const dnnl::convolution_forward::desc& desc) : shape(s), fwd_desc(desc) {}
};

memory::dims Dims4(int64_t a, int64_t b, int64_t c, int64_t d) { return {a, b, c, d}; }

// Input, weight and output descriptors with the layouts left to oneDNN (tag::any).
struct AnyDescs {
  memory::desc x, w, y;
  memory::dims stride{1, 1}, pad;
};

AnyDescs Any(const Shape& s) {
  return {memory::desc(Dims4(s.n, s.c, s.h, s.w), dt::f32, tag::any),
          memory::desc(Dims4(s.k, s.c, 3, 3), dt::f32, tag::any),
          memory::desc(Dims4(s.n, s.k, s.out_h(), s.out_w()), dt::f32, tag::any),
          {1, 1},
          {s.pad, s.pad}};
}

dnnl::convolution_forward::desc ForwardDesc(const Shape& s) {
  const AnyDescs d = Any(s);
  const auto prop = dnnl::prop_kind::forward_training;
  const auto alg = dnnl::algorithm::convolution_winograd;
  if (s.bias) {
    const memory::desc b({s.k}, dt::f32, tag::x);
    return dnnl::convolution_forward::desc(prop, alg, d.x, d.w, b, d.y, d.stride, d.pad, d.pad);
  }
  return dnnl::convolution_forward::desc(prop, alg, d.x, d.w, d.y, d.stride, d.pad, d.pad);
}

// nullptr: oneDNN has no Winograd kernel for this shape on this CPU (e.g. channels that are not a
// multiple of its vector block, or no AVX-512): the caller takes at::conv2d.
Plan* GetPlan(const Shape& s) {
  static std::mutex mutex;
  static std::map<Shape, Plan*> plans;
  static std::deque<std::unique_ptr<Plan>> storage;
  std::lock_guard<std::mutex> lock(mutex);
  const auto found = plans.find(s);
  if (found != plans.end()) return found->second;
  Plan* plan = nullptr;
  try {
    auto p = std::make_unique<Plan>(s, ForwardDesc(s));
    p->fwd_pd = dnnl::convolution_forward::primitive_desc(p->fwd_desc, UserScratchpad(), Engine());
    p->fwd = dnnl::convolution_forward(p->fwd_pd);
    p->x_plain = memory::desc(Dims4(s.n, s.c, s.h, s.w), dt::f32, tag::nchw);
    p->w_plain = memory::desc(Dims4(s.k, s.c, 3, 3), dt::f32, tag::oihw);
    p->b_plain = memory::desc({s.k}, dt::f32, tag::x);
    p->y_plain = memory::desc(Dims4(s.n, s.k, s.out_h(), s.out_w()), dt::f32, tag::nchw);
    p->x_in = Reorder(p->x_plain, p->fwd_pd.src_desc());
    p->w_in = Reorder(p->w_plain, p->fwd_pd.weights_desc());
    p->y_out = Reorder(p->fwd_pd.dst_desc(), p->y_plain);
    storage.push_back(std::move(p));
    plan = storage.back().get();
  } catch (const dnnl::error& e) {
    log::Debug("Winograd 3x3: none for [", s.n, ", ", s.c, ", ", s.h, ", ", s.w, "] -> ", s.k,
               " channels (", e.what(), "): at::conv2d");
  }
  plans.emplace(s, plan);
  return plan;
}

void EnsureBackward(Plan& p) {
  std::call_once(p.backward_once, [&p] {
    const Shape& s = p.shape;
    const AnyDescs d = Any(s);
    const auto alg = dnnl::algorithm::convolution_winograd;
    p.bd_pd = dnnl::convolution_backward_data::primitive_desc(
        dnnl::convolution_backward_data::desc(alg, d.x, d.w, d.y, d.stride, d.pad, d.pad),
        UserScratchpad(), Engine(), p.fwd_pd);
    p.bd = dnnl::convolution_backward_data(p.bd_pd);
    const auto bw_desc = s.bias ? dnnl::convolution_backward_weights::desc(
                                      alg, d.x, d.w, p.b_plain, d.y, d.stride, d.pad, d.pad)
                                : dnnl::convolution_backward_weights::desc(alg, d.x, d.w, d.y,
                                                                           d.stride, d.pad, d.pad);
    p.bw_pd = dnnl::convolution_backward_weights::primitive_desc(bw_desc, UserScratchpad(),
                                                                 Engine(), p.fwd_pd);
    p.bw = dnnl::convolution_backward_weights(p.bw_pd);
    p.gy_in = Reorder(p.y_plain, p.bd_pd.diff_dst_desc());
    p.gx_out = Reorder(p.bd_pd.diff_src_desc(), p.x_plain);
    p.gw_out = Reorder(p.bw_pd.diff_weights_desc(), p.w_plain);
    p.bd_same_w = p.bd_pd.weights_desc() == p.fwd_pd.weights_desc();
    if (!p.bd_same_w) p.w_in_bd = Reorder(p.w_plain, p.bd_pd.weights_desc());
    p.bw_same_gy = p.bw_pd.diff_dst_desc() == p.bd_pd.diff_dst_desc();
    if (!p.bw_same_gy) p.gy_in_bw = Reorder(p.y_plain, p.bw_pd.diff_dst_desc());
    p.bw_same_x = p.bw_pd.src_desc() == p.fwd_pd.src_desc();
    if (!p.bw_same_x) p.x_to_bw = Reorder(p.fwd_pd.src_desc(), p.bw_pd.src_desc());
  });
}

// The calling thread's scratchpad, grown to the largest a primitive asked for and kept: the
// Winograd transforms of a [4, 128, 128, 128] activation take over 100 MB, and a fresh block that
// large per call would be a fresh mmap whose page faults cost more than the convolution (oneDNN's
// own library-mode scratchpad is kept the same way). Calls finish (stream.wait) before the next
// one on the thread reuses it.
class ThreadScratchpad {
 public:
  memory For(const memory::desc& desc) {
    const size_t bytes = desc.get_size();
    if (bytes > capacity_) {
      void* p = nullptr;
      if (posix_memalign(&p, 64, bytes) != 0) throw std::bad_alloc();
      data_.reset(p);
      capacity_ = bytes;
    }
    return memory(desc, Engine(), data_.get());
  }

 private:
  struct Free {
    void operator()(void* p) const { std::free(p); }
  };
  std::unique_ptr<void, Free> data_;
  size_t capacity_ = 0;
};

memory Scratchpad(const memory::desc& desc) {
  thread_local ThreadScratchpad scratchpad;
  return scratchpad.For(desc);
}

struct Forwarded {
  torch::Tensor y, xb, wb;  // output (plain) and the blocked input and weights
};

Forwarded RunForward(Plan& p, const torch::Tensor& x, const torch::Tensor& w,
                     const torch::Tensor& b) {
  dnnl::stream& stream = Stream();
  const Shape& s = p.shape;
  Forwarded out;
  out.xb = Buffer(p.fwd_pd.src_desc());
  out.wb = Buffer(p.fwd_pd.weights_desc());
  const memory xb = Mem(p.fwd_pd.src_desc(), out.xb), wb = Mem(p.fwd_pd.weights_desc(), out.wb);
  Copy(p.x_in, Mem(p.x_plain, x), xb);
  Copy(p.w_in, Mem(p.w_plain, w), wb);
  const torch::Tensor yb = Buffer(p.fwd_pd.dst_desc());
  const memory ybm = Mem(p.fwd_pd.dst_desc(), yb);
  std::unordered_map<int, memory> args{
      {DNNL_ARG_SRC, xb},
      {DNNL_ARG_WEIGHTS, wb},
      {DNNL_ARG_DST, ybm},
      {DNNL_ARG_SCRATCHPAD, Scratchpad(p.fwd_pd.scratchpad_desc())}};
  if (s.bias) args.emplace(DNNL_ARG_BIAS, Mem(p.b_plain, b));
  p.fwd.execute(stream, args);
  out.y = torch::empty({s.n, s.k, s.out_h(), s.out_w()}, x.options());
  Copy(p.y_out, ybm, Mem(p.y_plain, out.y));
  stream.wait();
  return out;
}

struct Conv3x3Fn : torch::autograd::Function<Conv3x3Fn> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w,
                               const torch::Tensor& b, int64_t plan) {
    Plan& p = *reinterpret_cast<Plan*>(plan);
    Forwarded f = RunForward(p, x, w, b);
    ctx->saved_data["plan"] = plan;
    ctx->saved_data["xb"] = f.xb;
    ctx->saved_data["wb"] = f.wb;
    ctx->saved_data["w"] = w;
    return f.y;
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    Plan& p = *reinterpret_cast<Plan*>(ctx->saved_data["plan"].toInt());
    EnsureBackward(p);
    const Shape& s = p.shape;
    dnnl::stream& stream = Stream();
    const torch::Tensor gy = grad_outputs[0].contiguous();
    const torch::Tensor xb = ctx->saved_data["xb"].toTensor();
    const torch::Tensor wb = ctx->saved_data["wb"].toTensor();
    const bool need_x = ctx->needs_input_grad(0);
    const bool need_w = ctx->needs_input_grad(1) || (s.bias && ctx->needs_input_grad(2));
    const memory gy_plain = Mem(p.y_plain, gy);
    const torch::Tensor gyb = Buffer(p.bd_pd.diff_dst_desc());
    const memory gybm = Mem(p.bd_pd.diff_dst_desc(), gyb);
    Copy(p.gy_in, gy_plain, gybm);
    torch::Tensor gx, gw, gb;
    if (need_x) {
      memory wbd = Mem(p.fwd_pd.weights_desc(), wb);
      torch::Tensor wbd_buffer;
      if (!p.bd_same_w) {
        wbd_buffer = Buffer(p.bd_pd.weights_desc());
        wbd = Mem(p.bd_pd.weights_desc(), wbd_buffer);
        Copy(p.w_in_bd, Mem(p.w_plain, ctx->saved_data["w"].toTensor().contiguous()), wbd);
      }
      const torch::Tensor gxb = Buffer(p.bd_pd.diff_src_desc());
      const memory gxbm = Mem(p.bd_pd.diff_src_desc(), gxb);
      p.bd.execute(stream, {{DNNL_ARG_DIFF_DST, gybm},
                            {DNNL_ARG_WEIGHTS, wbd},
                            {DNNL_ARG_DIFF_SRC, gxbm},
                            {DNNL_ARG_SCRATCHPAD, Scratchpad(p.bd_pd.scratchpad_desc())}});
      gx = torch::empty({s.n, s.c, s.h, s.w}, gy.options());
      Copy(p.gx_out, gxbm, Mem(p.x_plain, gx));
    }
    if (need_w) {
      memory gyw = gybm;
      torch::Tensor gyw_buffer;
      if (!p.bw_same_gy) {
        gyw_buffer = Buffer(p.bw_pd.diff_dst_desc());
        gyw = Mem(p.bw_pd.diff_dst_desc(), gyw_buffer);
        Copy(p.gy_in_bw, gy_plain, gyw);
      }
      memory xw = Mem(p.fwd_pd.src_desc(), xb);
      torch::Tensor xw_buffer;
      if (!p.bw_same_x) {
        xw_buffer = Buffer(p.bw_pd.src_desc());
        const memory to = Mem(p.bw_pd.src_desc(), xw_buffer);
        Copy(p.x_to_bw, xw, to);
        xw = to;
      }
      const torch::Tensor gwb = Buffer(p.bw_pd.diff_weights_desc());
      const memory gwbm = Mem(p.bw_pd.diff_weights_desc(), gwb);
      std::unordered_map<int, memory> args{
          {DNNL_ARG_SRC, xw},
          {DNNL_ARG_DIFF_DST, gyw},
          {DNNL_ARG_DIFF_WEIGHTS, gwbm},
          {DNNL_ARG_SCRATCHPAD, Scratchpad(p.bw_pd.scratchpad_desc())}};
      if (s.bias) {
        gb = torch::empty({s.k}, gy.options());
        args.emplace(DNNL_ARG_DIFF_BIAS, Mem(p.b_plain, gb));
      }
      p.bw.execute(stream, args);
      gw = torch::empty({s.k, s.c, 3, 3}, gy.options());
      Copy(p.gw_out, gwbm, Mem(p.w_plain, gw));
    }
    stream.wait();
    return {gx, ctx->needs_input_grad(1) ? gw : torch::Tensor(),
            s.bias && ctx->needs_input_grad(2) ? gb : torch::Tensor(), torch::Tensor()};
  }
};

bool Float32Cpu(const torch::Tensor& t) {
  return t.device().is_cpu() && t.scalar_type() == torch::kFloat && t.layout() == torch::kStrided;
}

}  // namespace

bool WinogradConvolutionsEnabled() {
  return g_enabled.load(std::memory_order_relaxed) && FastLayersEnabled();
}

void SetWinogradConvolutions(bool enabled) { g_enabled.store(enabled, std::memory_order_relaxed); }

bool WinogradAvailable() {
  static const bool available =
      GetPlan(Shape{1, 16, 8, 8, 16, 1, false, at::get_num_threads()}) != nullptr;
  return available;
}

torch::Tensor Conv3x3(const torch::Tensor& x, const torch::Tensor& weight,
                      const torch::Tensor& bias, int64_t padding) {
  TORCH_CHECK(x.dim() == 4 && weight.dim() == 4 && weight.size(2) == 3 && weight.size(3) == 3 &&
                  weight.size(1) == x.size(1),
              "cyclevo: Conv3x3 expects x [B, C, H, W] and weight [K, C, 3, 3], got ", x.sizes(),
              " and ", weight.sizes());
  const bool applies = WinogradConvolutionsEnabled() && Float32Cpu(x) && Float32Cpu(weight) &&
                       (!bias.defined() || Float32Cpu(bias)) && padding >= 0 && padding <= 1 &&
                       x.size(2) + 2 * padding >= 3 && x.size(3) + 2 * padding >= 3 &&
                       x.numel() > 0;
  Plan* plan = applies ? GetPlan(Shape{x.size(0), x.size(1), x.size(2), x.size(3), weight.size(0),
                                       padding, bias.defined(), at::get_num_threads()})
                       : nullptr;
  if (plan == nullptr) return torch::conv2d(x, weight, bias, 1, padding);
  const torch::Tensor xc = x.contiguous(), wc = weight.contiguous();
  const torch::Tensor bc = bias.defined() ? bias.contiguous() : bias;
  const bool graph =
      torch::GradMode::is_enabled() &&
      (x.requires_grad() || weight.requires_grad() || (bias.defined() && bias.requires_grad()));
  // (A Function's inputs must be defined tensors in LibTorch 1.13: no bias is an empty one.)
  if (graph)
    return Conv3x3Fn::apply(xc, wc, bc.defined() ? bc : torch::empty({0}, x.options()),
                            reinterpret_cast<int64_t>(plan));
  torch::NoGradGuard no_grad;
  return RunForward(*plan, xc, wc, bc).y;
}

}  // namespace bodyslam::cyclevo

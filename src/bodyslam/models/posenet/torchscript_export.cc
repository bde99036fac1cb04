#include "bodyslam/models/posenet/torchscript_export.h"

#include <torch/script.h>
#include <torch/torch.h>

#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/posenet/torchscript_builder.h"

namespace bodyslam::models {
namespace fs = std::filesystem;

fs::path TorchScriptPathFor(const fs::path& pose_file) {
  return pose_file.parent_path() / (pose_file.stem().string() + ".torchscript.pt");
}

namespace {

std::string Flat(const std::string& dotted) {
  std::string name = dotted;
  for (char& c : name)
    if (c == '.') c = '_';
  return name;
}

std::string IntList(torch::ExpandingArray<2> a) { return Str("[", (*a)[0], ", ", (*a)[1], "]"); }

// Emits TorchScript lines for a module tree, registering its tensors on `script`.
class Emitter {
 public:
  explicit Emitter(torch::jit::Module& script) : script_(script) {}

  std::string Param(const std::string& name, const torch::Tensor& t) {
    if (!t.defined()) return "None";
    const std::string flat = Flat(name);
    script_.register_parameter(flat, t.detach().clone(), /*is_buffer=*/false);
    return "self." + flat;
  }
  std::string Buffer(const std::string& name, const torch::Tensor& t) {
    if (!t.defined()) return "None";
    const std::string flat = Flat(name);
    script_.register_buffer(flat, t.detach().clone());
    return "self." + flat;
  }

  void Line(const std::string& line) { code_ << "    " << line << "\n"; }

  // x = layer(x) for one leaf module; throws for a kind of layer it does not know.
  void Layer(const std::string& name, torch::nn::Module& m) {
    if (auto* pad = m.as<torch::nn::ReflectionPad2d>()) {
      const auto& p = *pad->options.padding();
      Line(Str("x = torch.reflection_pad2d(x, [", p[0], ", ", p[1], ", ", p[2], ", ", p[3], "])"));
    } else if (auto* conv = m.as<torch::nn::Conv2d>()) {
      const auto& o = conv->options;
      if (!c10::get_if<torch::ExpandingArray<2>>(&o.padding()) ||
          !c10::get_if<torch::enumtype::kZeros>(&o.padding_mode()))
        throw Error(Str("TorchScript export: conv '", name, "' uses a padding it cannot express"));
      Line(Str("x = torch.conv2d(x, ", Param(name + ".weight", conv->weight), ", ",
               Param(name + ".bias", conv->bias), ", ", IntList(o.stride()), ", ",
               IntList(*c10::get_if<torch::ExpandingArray<2>>(&o.padding())), ", ",
               IntList(o.dilation()), ", ", o.groups(), ")"));
    } else if (auto* in = m.as<torch::nn::InstanceNorm2d>()) {
      const auto& o = in->options;
      const bool stats = o.track_running_stats();
      Line(Str("x = torch.instance_norm(x, ", Param(name + ".weight", in->weight), ", ",
               Param(name + ".bias", in->bias), ", ",
               stats ? Buffer(name + ".running_mean", in->running_mean) : "None", ", ",
               stats ? Buffer(name + ".running_var", in->running_var) : "None", ", ",
               stats ? "False" : "True", ", ", o.momentum(), ", ", Double(o.eps()), ", False)"));
    } else if (auto* bn = m.as<torch::nn::BatchNorm2d>()) {
      const auto& o = bn->options;
      Line(Str("x = torch.batch_norm(x, ", Param(name + ".weight", bn->weight), ", ",
               Param(name + ".bias", bn->bias), ", ",
               Buffer(name + ".running_mean", bn->running_mean), ", ",
               Buffer(name + ".running_var", bn->running_var), ", False, ",
               o.momentum().value_or(0.1), ", ", Double(o.eps()), ", False)"));
    } else if (m.as<torch::nn::ReLU>()) {
      Line("x = torch.relu(x)");
    } else if (auto* leaky = m.as<torch::nn::LeakyReLU>()) {
      Line(Str("x = torch.leaky_relu(x, ", Double(leaky->options.negative_slope()), ")"));
    } else if (auto* seq = m.as<torch::nn::Sequential>()) {
      for (const auto& child : seq->named_children())
        Layer(name + "." + child.key(), *child.value());
    } else {
      throw Error(
          Str("TorchScript export: no TorchScript form for layer '", name, "' (", m.name(), ")"));
    }
  }

  std::string Code() const { return code_.str(); }

 private:
  static std::string Double(double v) {
    std::ostringstream out;
    out.precision(17);
    out << v;
    std::string s = out.str();
    if (s.find_first_of(".eE") == std::string::npos) s += ".0";
    return s;
  }
  torch::jit::Module& script_;
  std::ostringstream code_;
};

}  // namespace

void WritePoseTorchScript(torch::nn::Module& encoder, torch::nn::Module& pose_tail,
                          const PoseInputSpec& spec, const fs::path& out) {
  const auto* e = encoder.as<cyclevo::EncoderImpl>();
  const auto* p = pose_tail.as<cyclevo::PoseTailImpl>();
  if ((e && (e->inputs().coordinates || e->inputs().flow || !e->inputs().image)) ||
      (p && p->pool() != cyclevo::PosePool::kMean))
    throw Error(
        "TorchScript export: model.coordinates, model.flow_input and model.pose_pool other than "
        "mean are not exported yet; use the pose file");
  torch::jit::Module script("BodySlamCycleVoPose");
  Emitter emit(script);
  emit.Line("x = torch.cat([prev, cur], 1)");
  // Encoder: its children in order (a Sequential of known layers).
  for (const auto& child : encoder.named_children())
    emit.Layer("encoder." + child.key(), *child.value());
  // Pose tail: conv, ReLU, global average pool, Linear, ReLU, Linear (PoseTailImpl::Raw).
  const auto tail = pose_tail.named_children();
  for (const char* name : {"conv", "hidden", "out"})
    if (!tail.contains(name))
      throw Error(Str("TorchScript export: the pose tail has no '", name, "' layer"));
  const std::string tail_keys = [&] {
    std::string keys;
    for (const auto& c : tail) keys += c.key() + " ";
    return keys;
  }();
  if (tail.size() != 3)
    throw Error(Str("TorchScript export: unexpected pose tail layers: ", tail_keys));
  auto* conv = tail["conv"]->as<torch::nn::Conv2d>();
  auto* hidden = tail["hidden"]->as<torch::nn::Linear>();
  auto* out_layer = tail["out"]->as<torch::nn::Linear>();
  if (!conv || !hidden || !out_layer)
    throw Error("TorchScript export: the pose tail's layers are not conv/linear/linear");
  emit.Layer("pose_tail.conv", *conv);
  emit.Line("x = torch.relu(x)");
  emit.Line("x = x.mean([2, 3])");
  emit.Line(Str("x = torch.relu(torch.linear(x, ",
                emit.Param("pose_tail.hidden.weight", hidden->weight), ", ",
                emit.Param("pose_tail.hidden.bias", hidden->bias), "))"));
  emit.Line(Str("raw = torch.linear(x, ", emit.Param("pose_tail.out.weight", out_layer->weight),
                ", ", emit.Param("pose_tail.out.bias", out_layer->bias), ")"));
  // PoseFromVector7: t, normalised q with w >= 0, R from q (normalised again, as
  // geometry::QuaternionWxyzToRotation does), M = [R t; 0 0 0 1].
  emit.Line("t = raw[:, 0:3]");
  emit.Line("q = raw[:, 3:7]");
  emit.Line("q = q / torch.clamp_min(q.norm(2, -1, True), 1e-12)");
  emit.Line("sign = torch.where(q[:, 0] < 0, -torch.ones_like(q[:, 0]), torch.ones_like(q[:, 0]))");
  emit.Line("q = q * sign.unsqueeze(1)");
  emit.Line("q = q / torch.clamp_min(q.norm(2, -1, True), 1e-12)");
  emit.Line("w = q[:, 0]");
  emit.Line("qx = q[:, 1]");
  emit.Line("qy = q[:, 2]");
  emit.Line("qz = q[:, 3]");
  emit.Line(
      "R = torch.stack([1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), "
      "2 * (qx * qz + w * qy), 2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), "
      "2 * (qy * qz - w * qx), 2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), "
      "1 - 2 * (qx * qx + qy * qy)], -1).reshape([-1, 3, 3])");
  emit.Line("top = torch.cat([R, t.unsqueeze(2)], 2)");
  emit.Line("bottom = torch.zeros([raw.size(0), 1, 4], dtype=raw.dtype, device=raw.device)");
  emit.Line("bottom[:, 0, 3] = 1.0");
  emit.Line("return torch.cat([top, bottom], 1)");

  script.register_attribute("crop", c10::IntType::get(), static_cast<int64_t>(spec.crop));
  script.register_attribute("resize_shorter", c10::IntType::get(),
                            static_cast<int64_t>(spec.resize_shorter));
  script.register_attribute("format", c10::StringType::get(), std::string(kTorchScriptFormat));
  script.register_attribute("version", c10::IntType::get(), static_cast<int64_t>(1));
  const std::string source =
      "def forward(self, prev: Tensor, cur: Tensor) -> Tensor:\n" + emit.Code();
  try {
    script.define(source);
  } catch (const c10::Error& e) {
    throw Error(Str("TorchScript export: the generated module does not compile: ",
                    e.what_without_backtrace(), "\n", source));
  }
  script.eval();
  fs::path tmp = out;
  tmp += ".tmp";
  script.save(tmp.string());
  std::error_code ec;
  fs::rename(tmp, out, ec);
  if (ec) throw Error(Str("cannot write '", out.string(), "': ", ec.message()));
}

}  // namespace bodyslam::models

// The CycleVO networks as LibTorch modules (paper section 3.1, Fig. 2; docs/architecture.md "One
// CycleVO training step").
//
// Frames are NCHW RGB tensors scaled to [-1, 1]. A generator sees two frames concatenated to 6
// channels: [f_prev, f_cur] to estimate their relative pose, [f, f] to translate one frame.
//
//   Generator g_ab(NetworkOptions{});
//   RelativePose m12 = g_ab->Pose(f1, f2);          // prev_from_cur
//   torch::Tensor fake2 = g_ab->Translate(f1, m12);  // f1 moved by m12: an estimate of f2
//
// Every module is device-agnostic: move it with `->to(device)` and feed tensors on that device.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "bodyslam/models/cyclevo/options.h"

namespace bodyslam::cyclevo {

inline constexpr int kImageChannels = 3;  // RGB
inline constexpr int kPoseDims = 7;       // t (3) + quaternion (4, w first)
// Depth range of translate mode `warp` (in the units of the pose tail's t; monocular, so only
// the ratio of depth to t matters).
inline constexpr double kWarpMinDepth = 0.1;
inline constexpr double kWarpMaxDepth = 100.0;

// A batch of relative poses from a pose tail. For G_AB on (f_prev, f_cur) it is `prev_from_cur`
// (the current camera's pose in the previous camera's frame); for G_BA on (f_cur, f_prev) it is
// `cur_from_prev`.
struct RelativePose {
  torch::Tensor t;  // [B, 3] unscaled translation
  torch::Tensor q;  // [B, 4] unit quaternion (w, x, y, z) with w >= 0
  torch::Tensor R;  // [B, 3, 3] rotation of q
  torch::Tensor M;  // [B, 4, 4] = [R t; 0 0 0 1]

  // The conditioning vector (t, q) [B, 7].
  torch::Tensor Vector7() const { return torch::cat({t, q}, 1); }
  RelativePose Detached() const { return {t.detach(), q.detach(), R.detach(), M.detach()}; }
};

// Builds a RelativePose from raw pose-tail outputs [B, 7] = (t, q unnormalised): q is normalised,
// its sign chosen so that w >= 0 (q and -q are the same rotation; the conditioning must not see
// the difference), and converted to R and M. Differentiable.
RelativePose PoseFromVector7(const torch::Tensor& raw);
// The same for given motion matrices [B, 4, 4] (e.g. a pose from PnP), q from R.
RelativePose PoseFromMatrix(const torch::Tensor& M);
// Identity motions (t = 0, q = (1, 0, 0, 0)) for a batch, as the identity loss uses.
RelativePose IdentityPose(int64_t batch, const torch::TensorOptions& options);

// Inverse warping (translate mode `warp`): the frame seen from a camera at `pose7` (t, q with w
// first) = source_from_target, X_source = R X_target + t, given the target's z-depth [B, 1, H, W].
// Each target pixel (u, v) (pixel centres at integers, principal point ((W-1)/2, (H-1)/2),
// focal `focal` px) is back-projected with its depth, moved into the source camera, projected and
// sampled bilinearly from `source` [B, C, H, W] (border padding). Differentiable in all inputs.
// For G_AB, Translate(f_prev, prev_from_cur) warps f_prev to the current view.
torch::Tensor WarpFrame(const torch::Tensor& source, const torch::Tensor& target_depth,
                        const torch::Tensor& pose7, double focal);

// A source frame inversely warped into the target view, and where that is meaningful.
struct WarpedView {
  torch::Tensor image;  // [B, C, H, W], sampled bilinearly (border padding)
  torch::Tensor valid;  // [B, 1, H, W] float 1/0: target depth > 0, in front of the source camera
                        // and projected inside the source frame
};
// WarpFrame with per-sample pinhole intrinsics [B, 4] = (fx, fy, cx, cy), in the frames' pixels.
WarpedView WarpWithIntrinsics(const torch::Tensor& source, const torch::Tensor& target_depth,
                              const torch::Tensor& pose7, const torch::Tensor& intrinsics);

// The geometry of a training batch for translate mode `depth` (f1 = previous, f2 = current).
struct ViewGeometry {
  torch::Tensor depth1, depth2;  // [B, 1, H, W] z-depth in model.translation_unit_m, 0 = none
  torch::Tensor intrinsics;      // [B, 4] fx, fy, cx, cy of the crops
  bool defined() const { return intrinsics.defined(); }
};

// x + block(x), block = [ReflectionPad(1), Conv3x3, Norm, ReLU, ReflectionPad(1), Conv3x3, Norm].
class ResidualBlockImpl : public torch::nn::Module {
 public:
  ResidualBlockImpl(int channels, Norm norm);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Sequential block_{nullptr};
};
TORCH_MODULE(ResidualBlock);

// What the encoder's first layer reads (model.image_input, model.flow_input, model.coordinates).
struct EncoderInputs {
  bool image = true;         // the pair's 6 colour channels
  bool flow = false;         // DenseFlow(prev, cur, flow_levels) * kFlowInputScale, 2 channels
  bool coordinates = false;  // PixelCoordinates, 2 channels
  std::vector<int> flow_levels = {kFlowLevels};
  int Channels() const;
};

// Encoder E: ReflectionPad(3), Conv7x7 6->w0, Norm, ReLU; per further width: Conv3x3 stride 2,
// Norm, ReLU. [B, 6, H, W] -> z [B, w_last, H/4, W/4] for the paper's widths.
class EncoderImpl : public torch::nn::Module {
 public:
  explicit EncoderImpl(const NetworkOptions& options);
  // pair [B, 6, H, W]; EncoderInput gives the first layer what inputs() names.
  torch::Tensor forward(const torch::Tensor& pair);
  const EncoderInputs& inputs() const { return inputs_; }

 private:
  torch::nn::Sequential layers_{nullptr};
  EncoderInputs inputs_;
};
TORCH_MODULE(Encoder);

// [B, 2, H, W] for a tensor `like` [B, C, H, W]: each pixel's x (channel 0) and y (channel 1),
// from -1 at the first pixel centre to 1 at the last (model.coordinates).
torch::Tensor PixelCoordinates(const torch::Tensor& like);

// The encoder's first layer input for a pair [B, 6, H, W] (prev in channels 0-2, cur in 3-5):
// in this order, the pair, the flow and the coordinates, each where `inputs` asks for it.
torch::Tensor EncoderInput(const torch::Tensor& pair, const EncoderInputs& inputs);

// model.pose_pool: moments. z [B, C, h, w] -> [B, 3C]: per channel mean(z), mean(x z), mean(y z),
// x and y the PixelCoordinates of z's grid.
torch::Tensor MomentsPool(const torch::Tensor& z);

// Pose tail P: Conv3x3 stride 2 w_last->pose_conv_width, ReLU, a pool over positions
// (model.pose_pool: the global average, or with its first moments, or none), Linear->pose_hidden,
// ReLU, Linear->7, then PoseFromVector7. The final Linear's bias starts at
// the identity motion (t = 0, q = (1, 0, 0, 0)) so the first quaternions are far from 0.
class PoseTailImpl : public torch::nn::Module {
 public:
  explicit PoseTailImpl(const NetworkOptions& options);
  RelativePose forward(const torch::Tensor& z);
  // The raw 7 outputs before normalisation [B, 7].
  torch::Tensor Raw(const torch::Tensor& z);
  // Sets the final Linear's bias to the identity motion (done at construction and after
  // InitWeights).
  void ResetOutputBias();
  PosePool pool() const { return pool_; }

 private:
  torch::nn::Conv2d conv_{nullptr};
  torch::nn::Linear hidden_{nullptr}, out_{nullptr};
  PosePool pool_ = PosePool::kMean;
};
TORCH_MODULE(PoseTail);

// Pose conditioning: the 7-vector (t, q) tiled over z's grid as 7 extra channels, then a 1x1 conv
// back to z's width. z [B, C, h, w], pose7 [B, 7] -> [B, C, h, w].
class PoseConditioningImpl : public torch::nn::Module {
 public:
  explicit PoseConditioningImpl(const NetworkOptions& options);
  torch::Tensor forward(const torch::Tensor& z, const torch::Tensor& pose7);

 private:
  torch::nn::Conv2d fuse_{nullptr};
};
TORCH_MODULE(PoseConditioning);

// Decoder G: residual blocks at the bottleneck width; per encoder downsampling one x2 upsampling
// (nearest + Conv3x3 + ReLU, halving the width back along encoder_widths); ReflectionPad(3),
// Conv7x7 ->3, Tanh. [B, w_last, h, w] -> [B, 3, H, W] in [-1, 1]. For translate `warp` the
// last conv has 1 channel and no Tanh: the logit of the target view's disparity.
class DecoderImpl : public torch::nn::Module {
 public:
  explicit DecoderImpl(const NetworkOptions& options);
  torch::Tensor forward(const torch::Tensor& z);

 private:
  torch::nn::Sequential layers_{nullptr};
};
TORCH_MODULE(Decoder);

// model.depth_head: a training-only head on the encoder's map, z [B, C, h, w] -> [B, 1, h, w],
// Conv3x3 C->32, ReLU, Conv3x3 32->1: the log inverse depth of the pair's first frame, up to an
// offset (loss.depth_weight scores it scale-invariantly). It makes the encoder tell near tissue
// from far, which is what separates a sideways step from a turn. The pose file leaves it out.
class DepthHeadImpl : public torch::nn::Module {
 public:
  explicit DepthHeadImpl(const NetworkOptions& options);
  torch::Tensor forward(const torch::Tensor& z);

 private:
  torch::nn::Sequential layers_{nullptr};
};
TORCH_MODULE(DepthHead);

// One CycleVO generator (G_AB or G_BA) with its own E, P, conditioning and G.
class GeneratorImpl : public torch::nn::Module {
 public:
  explicit GeneratorImpl(const NetworkOptions& options);

  // Pose mode: P(E([first, second])). For G_AB on (f_prev, f_cur): prev_from_cur.
  RelativePose Pose(const torch::Tensor& first, const torch::Tensor& second);
  // With model.depth_head: the same pose, and the head's log inverse depth of `first` from the
  // same encoder pass.
  struct PoseAndDepth {
    RelativePose pose;
    torch::Tensor log_inverse_depth;  // [B, 1, h, w] at the encoder map's size
  };
  PoseAndDepth PoseWithDepth(const torch::Tensor& first, const torch::Tensor& second);
  // Translate mode: G(cond(E([frame, frame]), pose7)); pose7 is [B, 7] = (t, q with w first).
  // With translate `warp`: WarpFrame(frame, TargetDepth(frame, pose7), pose7, focal). Translate
  // `depth` has no decoder: its frames are warped by WarpWithIntrinsics with the data's depth
  // (ComputeGeneratorLosses), and this throws.
  torch::Tensor Translate(const torch::Tensor& frame, const torch::Tensor& pose7);
  // Translate `warp` only: the depth of the view `frame` moved by pose7 [B, 1, H, W].
  torch::Tensor TargetDepth(const torch::Tensor& frame, const torch::Tensor& pose7);
  torch::Tensor Translate(const torch::Tensor& frame, const RelativePose& pose) {
    return Translate(frame, pose.Vector7());
  }

  Encoder encoder{nullptr};
  PoseTail pose_tail{nullptr};
  PoseConditioning conditioning{nullptr};  // null for translate `depth`
  Decoder decoder{nullptr};                // null for translate `depth`
  DepthHead depth_head{nullptr};           // null unless model.depth_head

 private:
  NetworkOptions options_;
};
TORCH_MODULE(Generator);

// PatchGAN discriminator with LSGAN targets (no sigmoid): [B, 3, H, W] -> patch scores
// [B, 1, h, w]. See DiscriminatorOptions::variant for the two layouts.
class DiscriminatorImpl : public torch::nn::Module {
 public:
  explicit DiscriminatorImpl(const NetworkOptions& options);
  torch::Tensor forward(const torch::Tensor& image);

 private:
  torch::nn::Sequential layers_{nullptr};
};
TORCH_MODULE(Discriminator);

// Applies options.init to every Conv2d/Linear of `module`: `normal` draws weights from
// N(0, init_gain) and zeroes biases, `torch` keeps LibTorch's defaults. Called by the
// constructors of Generator (which then resets the pose tail's identity bias) and Discriminator.
void InitWeights(torch::nn::Module& module, const NetworkOptions& options);

// Sets requires_grad = false on every parameter of the given modules that requires it, and
// restores them on destruction. Used to keep the discriminators out of the generator's graph
// (CycleGAN's set_requires_grad), so a generator backward never touches their gradients.
class FrozenParameters {
 public:
  explicit FrozenParameters(const std::vector<torch::nn::Module*>& modules);
  ~FrozenParameters();
  FrozenParameters(const FrozenParameters&) = delete;
  FrozenParameters& operator=(const FrozenParameters&) = delete;

 private:
  std::vector<torch::Tensor> frozen_;
};

}  // namespace bodyslam::cyclevo

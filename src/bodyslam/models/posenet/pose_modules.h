// The pose network as modules: E + P under the state names of a pose file ("encoder.*",
// "pose_tail.*", which are also a Generator's, "G_AB.encoder.*"), and the `model` section that a
// pose file carries. PoseEstimator loads into them; the bench and the tests build random pose
// files from them. Torch translation units only.
#pragma once

#include <torch/torch.h>

#include "bodyslam/core/options.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/options.h"

namespace bodyslam::models {

// The modules with LibTorch's default initialisation (cyclevo::InitWeights and
// PoseTail::ResetOutputBias give a Generator's).
struct PoseNetImpl : torch::nn::Module {
  explicit PoseNetImpl(const cyclevo::NetworkOptions& options) {
    encoder = register_module("encoder", cyclevo::Encoder(options));
    pose_tail = register_module("pose_tail", cyclevo::PoseTail(options));
  }
  cyclevo::Encoder encoder{nullptr};
  cyclevo::PoseTail pose_tail{nullptr};
};
TORCH_MODULE(PoseNet);

// NetworkOptions wrapped so the YAML has a `model` section (as in a training config).
struct NetworkDoc {
  cyclevo::NetworkOptions model;
  void Visit(OptionVisitor& v) { v.Section("model", model); }
  void Check() const { CheckSection("model", model); }
};

}  // namespace bodyslam::models

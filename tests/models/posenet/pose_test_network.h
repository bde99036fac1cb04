// The pose network (encoder E + pose tail P) as a module tree with the pose file's key names, and
// the `model` section that pose files carry: what the posenet tests build random pose files from.
#pragma once

#include <torch/torch.h>

#include "bodyslam/core/options.h"
#include "bodyslam/models/cyclevo/networks.h"

namespace bodyslam::models::testing {

struct Net : torch::nn::Module {
  explicit Net(const cyclevo::NetworkOptions& o) {
    encoder = register_module("encoder", cyclevo::Encoder(o));
    pose_tail = register_module("pose_tail", cyclevo::PoseTail(o));
  }
  cyclevo::Encoder encoder{nullptr};
  cyclevo::PoseTail pose_tail{nullptr};
};

struct NetworkDoc {
  cyclevo::NetworkOptions model;
  void Visit(OptionVisitor& v) { v.Section("model", model); }
  void Check() const {}
};

}  // namespace bodyslam::models::testing

// The pose network (encoder E + pose tail P) as a module tree with the pose file's key names, and
// the `model` section that pose files carry: what the posenet tests build random pose files from.
#pragma once

#include <torch/torch.h>

#include "bodyslam/models/posenet/pose_modules.h"

namespace bodyslam::models::testing {

using Net = PoseNetImpl;  // by value: net.encoder, net.pose_tail
using models::NetworkDoc;

}  // namespace bodyslam::models::testing

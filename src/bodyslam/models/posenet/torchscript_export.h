// TorchScript form of the pose network (encoder E + pose tail P of G_AB), for use from Python
// (`torch.jit.load`) or any TorchScript runtime, without this library.
//
// The module is built directly in C++ (no Python, no tracing): the network's parameters become
// attributes with flattened names ("encoder.layers.1.weight" -> "encoder_layers_1_weight") and
// its forward is TorchScript source generated from the module tree, op for op what the LibTorch
// modules compute:
//
//   forward(prev, cur) -> M     prev, cur: [B, 3, crop, crop] RGB in [-1, 1] (pixel / 127.5 - 1)
//                               M: [B, 4, 4] float prev_from_cur (rotation from the normalised
//                               quaternion, translation unscaled, in network units)
//   attributes: crop, resize_shorter (the input spec of the pose file), format, version
#pragma once

#include <filesystem>

namespace bodyslam::models {

inline constexpr char kTorchScriptFormat[] = "bodyslam.cyclevo_pose.torchscript";

// `<out's folder>/<out's stem>.torchscript.pt` — where `bodyslam export --torchscript` writes.
std::filesystem::path TorchScriptPathFor(const std::filesystem::path& pose_file);

}  // namespace bodyslam::models

// Writes an exported CycleVO pose file (the layout ExportPoseNetwork writes, see
// models/posenet/pose_network.h) with a tiny, randomly initialised encoder + pose tail.
#pragma once

#include <torch/torch.h>

#include <filesystem>

#include "bodyslam/core/config.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/options.h"
#include "bodyslam/models/posenet/module_state.h"
#include "bodyslam/models/posenet/pose_network.h"

namespace bodyslam::slam::testing {

struct TinyPoseNetImpl : torch::nn::Module {
  explicit TinyPoseNetImpl(const cyclevo::NetworkOptions& o) {
    encoder = register_module("encoder", cyclevo::Encoder(o));
    pose_tail = register_module("pose_tail", cyclevo::PoseTail(o));
  }
  cyclevo::Encoder encoder{nullptr};
  cyclevo::PoseTail pose_tail{nullptr};
};
TORCH_MODULE(TinyPoseNet);

struct TinyNetworkDoc {
  cyclevo::NetworkOptions model;
  void Visit(OptionVisitor& v) { v.Section("model", model); }
  void Check() const { CheckSection("model", model); }
};

inline void WriteTinyPoseFile(const std::filesystem::path& file) {
  TinyNetworkDoc doc;
  doc.model.crop = 32;
  doc.model.encoder_widths = {8, 16, 32};
  doc.model.residual_blocks = 2;
  doc.model.pose_conv_width = 16;
  doc.model.pose_hidden = 16;
  doc.model.discriminator.base_width = 8;
  doc.model.discriminator.n_layers = 2;
  torch::manual_seed(7);
  TinyPoseNet net(doc.model);
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(models::kPoseFileFormat)));
  archive.write("version", c10::IValue(models::kPoseFileVersion));
  archive.write("network", c10::IValue(ToYaml(doc, /*with_docs=*/false)));
  archive.write("crop", c10::IValue(static_cast<int64_t>(32)));
  archive.write("resize_shorter", c10::IValue(static_cast<int64_t>(0)));
  models::SaveModuleState(archive, "", *net);
  models::SaveArchiveAtomic(archive, file);
}

}  // namespace bodyslam::slam::testing

// Writes an exported CycleVO pose file (the layout ExportPoseNetwork writes, see
// models/posenet/pose_network.h) with a tiny, randomly initialised encoder + pose tail (the
// posenet tests' module tree, tests/models/posenet/pose_test_network.h).
#pragma once

#include <torch/torch.h>

#include <filesystem>

#include "bodyslam/core/config.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/options.h"
#include "bodyslam/models/posenet/module_state.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "models/posenet/pose_test_network.h"

namespace bodyslam::slam::testing {

inline void WriteTinyPoseFile(const std::filesystem::path& file) {
  models::testing::NetworkDoc doc;
  doc.model.crop = 32;
  doc.model.encoder_widths = {8, 16, 32};
  doc.model.residual_blocks = 2;
  doc.model.pose_conv_width = 16;
  doc.model.pose_hidden = 16;
  doc.model.discriminator.base_width = 8;
  doc.model.discriminator.n_layers = 2;
  torch::manual_seed(7);
  models::testing::Net net(doc.model);
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(models::kPoseFileFormat)));
  archive.write("version", c10::IValue(models::kPoseFileVersion));
  archive.write("network", c10::IValue(ToYaml(doc, /*with_docs=*/false)));
  archive.write("crop", c10::IValue(static_cast<int64_t>(32)));
  archive.write("resize_shorter", c10::IValue(static_cast<int64_t>(0)));
  models::SaveModuleState(archive, "", net);
  models::SaveArchiveAtomic(archive, file);
}

}  // namespace bodyslam::slam::testing

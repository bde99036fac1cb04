// SCARED (EndoVis 2019 "Stereo Correspondence And Reconstruction of Endoscopic Data") keyframe
// folders, `dataset_N/keyframe_M/`, read as they are distributed. Every SCARED convention is in
// scared.cc, with its source; docs/datasets.md summarises them.
#pragma once

#include <filesystem>

#include "bodyslam/core/options.h"
#include "bodyslam/datasets/convert_util.h"

namespace bodyslam::datasets {

struct ScaredOptions {
  double depth_unit_m = 1e-5;
  bool rectify = false;
  double rectify_alpha = -1;
  double fps = 0;
  void Visit(OptionVisitor& v);
  void Check() const;
};

// True when `dir` looks like a SCARED keyframe folder (endoscope_calibration.yaml,
// data/frame_data.tar.gz, an extracted data/frame_data/ or Left_Image.png).
bool LooksLikeScared(const std::filesystem::path& dir);

// Converts one keyframe folder into the sequence folder `out`. With data/rgb.mp4: the left view
// of every video frame, its pose from data/frame_data.tar.gz (or the extracted
// data/frame_data/frame_dataNNNNNN.json) and its depth from data/scene_points.tar.gz (each
// optional). Without a video: the keyframe alone (Left_Image.png, left_depth_map.tiff, identity
// pose). The calibration is endoscope_calibration.yaml, else the first frame data JSON's
// "camera-calibration". Errors name the file and frame.
ConvertSummary ConvertScared(const std::filesystem::path& keyframe_dir,
                             const std::filesystem::path& out, const ScaredOptions& options,
                             const FrameSelection& selection);

}  // namespace bodyslam::datasets

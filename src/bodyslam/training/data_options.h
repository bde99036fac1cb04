// Options of CycleVO's training data (config section `data`).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"

namespace bodyslam::training {

enum class BadFrames { kFail, kSkip };
inline constexpr EnumName<BadFrames> kBadFramesNames[] = {{"fail", BadFrames::kFail},
                                                          {"skip", BadFrames::kSkip}};

// Depth of the training frames: none, or each source's own depth/ maps.
enum class DataDepth { kNone, kSequence };
inline constexpr EnumName<DataDepth> kDataDepthNames[] = {{"none", DataDepth::kNone},
                                                          {"sequence", DataDepth::kSequence}};

struct DataOptions {
  std::vector<std::filesystem::path> train;
  std::vector<std::filesystem::path> val;
  int crop = 128;
  int resize_shorter = 0;
  int step = 1;
  int step_max = 0;
  bool reverse = false;
  bool augment = false;
  double color_jitter = 0;
  int workers = 2;
  int prefetch = 4;
  int cache_mb = 1024;
  BadFrames bad_frames = BadFrames::kFail;
  DataDepth depth = DataDepth::kNone;

  void Visit(OptionVisitor& v) {
    v.Field("train", train,
            "Training sources: sequence folders (rgb/ + intrinsics.yaml) or video files (any "
            "mix).");
    v.Field("val", val,
            "Validation sequences with groundtruth.txt: CycleVO's chained poses are scored "
            "against them.");
    v.Field("crop", crop, "Side of the square centre crop (pixels); the paper uses 128.");
    v.Field("resize_shorter", resize_shorter,
            "Resize the shorter side to this before cropping (0 = crop the original frame).\n"
            "The paper crops the original frames, which keeps the receptive field undistorted.");
    v.Field("step", step, "Pair step: frame i with frame i + step (1 = consecutive frames).");
    v.Field("step_max", step_max,
            "Also pair frame i with i + s for every s from step to step_max (0 = step only).\n"
            "Faster motion from the same video.");
    v.Field("reverse", reverse,
            "Also train on every pair reversed (frame i + step as the previous frame).\n"
            "The camera withdrawing, which forward-moving training video rarely shows.");
    v.Field("augment", augment,
            "Random horizontal flip and brightness/contrast jitter (same for both frames).");
    v.Field("color_jitter", color_jitter,
            "With augment: colour and exposure jitter of this amplitude, log scale (0 = off).\n"
            "A gain per colour channel and a gamma for the pair, and a gain per frame\n"
            "(auto-exposure between frames).");
    v.Field("workers", workers,
            "Background decode/crop threads (0 = in the training thread).\n"
            "When > 0 the network never waits on I/O.");
    v.Field("prefetch", prefetch, "Batches prepared ahead of the trainer.");
    v.Field("cache_mb", cache_mb,
            "MiB of cropped frames cached after first decode (0 = none).\n"
            "Random access into videos is slow, so small and medium datasets are decoded once.");
    v.Enum("bad_frames", bad_frames, kBadFramesNames,
           "Unreadable frame: fail naming it, or skip it and record it.\n"
           "fail stops with the frame's file; skip logs it, uses the next pair instead and\n"
           "records it in the run's skipped_frames.txt.");
    v.Enum("depth", depth, kDataDepthNames,
           "Depth of the training frames for model.translate: depth (view synthesis).\n"
           "none: no depth is loaded. sequence: each source's own depth/ maps (synthetic data, or\n"
           "RGB-D sequences), brought to the crop like the frames (area resize, pixels without\n"
           "depth stay 0). For a plain video, write the depth maps of a depth network into the\n"
           "sequence first.");
  }
  void Check() const {
    CHECK_OPTION_GE(crop, 8);
    CheckOption(resize_shorter == 0 || resize_shorter >= crop, "resize_shorter",
                Str("must be 0 or >= crop (", crop, "), got ", resize_shorter));
    CHECK_OPTION_GE(step, 1);
    CheckOption(step_max == 0 || step_max >= step, "step_max",
                Str("must be 0 or >= step (", step, "), got ", step_max));
    CHECK_OPTION_IN(color_jitter, 0, 0.5);
    CheckOption(color_jitter == 0 || augment, "color_jitter",
                "needs data.augment: true (it is part of the augmentation)");
    CHECK_OPTION_GE(workers, 0);
    CHECK_OPTION_GE(prefetch, 1);
    CHECK_OPTION_GE(cache_mb, 0);
  }
};

}  // namespace bodyslam::training

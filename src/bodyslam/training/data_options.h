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
  // Training sources: sequence folders (rgb/ + intrinsics.yaml) or video files, in any mix.
  std::vector<std::filesystem::path> train;
  // Validation sequences (with groundtruth.txt): CycleVO's chained poses are scored against them.
  std::vector<std::filesystem::path> val;
  // Side of the square centre crop fed to the networks (pixels); the paper uses 128.
  int crop = 128;
  // Resize so the shorter image side has this many pixels before cropping (0 = no resize: the
  // paper crops the original frames, which keeps the receptive field undistorted).
  int resize_shorter = 0;
  // Pair step: frame i is paired with frame i + step (1 = consecutive frames).
  int step = 1;
  // Also pair frame i with every step up to step_max (0 = `step` only): faster motion from the
  // same video.
  int step_max = 0;
  // Also train on every pair reversed (frame i + step as the previous frame): the camera's
  // withdrawal, which forward-moving training video rarely shows.
  bool reverse = false;
  // Random horizontal flip and brightness/contrast jitter, identical for both frames of a pair.
  bool augment = false;
  // With augment: colour and exposure jitter of amplitude color_jitter (log scale): a gain per
  // colour channel and a gamma for the pair, and a gain per frame (auto-exposure between frames).
  double color_jitter = 0;
  // Background threads that decode and crop; the network never waits on I/O when > 0.
  int workers = 2;
  // Batches prepared ahead of the trainer.
  int prefetch = 4;
  // Memory for cropped frames kept after their first decode (MiB; 0 = no cache). Random access
  // into videos is slow, so small and medium datasets are decoded once.
  int cache_mb = 1024;
  // A frame that cannot be read: `fail` stops with the frame's file, `skip` logs it, uses the
  // next pair instead and records it in the run's skipped_frames.txt.
  BadFrames bad_frames = BadFrames::kFail;
  // Depth of the training frames, for model.translate: depth (view synthesis). `none`: no
  // depth is loaded. `sequence`: each source's own depth/ maps (synthetic data, or RGB-D
  // sequences), brought to the crop like the frames (area resize, pixels without depth stay 0).
  // For a plain video, write the depth maps of a depth network into the sequence first.
  DataDepth depth = DataDepth::kNone;

  void Visit(OptionVisitor& v) {
    v.Field("train", train, "Training sources: sequence folders or video files (any mix).");
    v.Field("val", val, "Validation sequences with groundtruth.txt.");
    v.Field("crop", crop, "Side of the square centre crop (pixels); the paper uses 128.");
    v.Field("resize_shorter", resize_shorter,
            "Resize the shorter side to this before cropping (0 = crop the original frame).");
    v.Field("step", step, "Pair step: frame i with frame i + step.");
    v.Field("step_max", step_max,
            "Also pair frame i with i + s for every s from step to step_max (0 = step only).");
    v.Field("reverse", reverse, "Also train on every pair reversed (the camera withdrawing).");
    v.Field("augment", augment,
            "Random flip and brightness/contrast jitter (same for both frames).");
    v.Field("color_jitter", color_jitter,
            "With augment: log-amplitude of a per-channel gain and gamma per pair and a gain per "
            "frame (0 = off).");
    v.Field("workers", workers, "Background decode/crop threads (0 = in the training thread).");
    v.Field("prefetch", prefetch, "Batches prepared ahead.");
    v.Field("cache_mb", cache_mb, "MiB of cropped frames cached after first decode (0 = none).");
    v.Enum("bad_frames", bad_frames, kBadFramesNames,
           "Unreadable frame: fail naming it, or skip it and record it.");
    v.Enum("depth", depth, kDataDepthNames,
           "Depth of the training frames for model.translate: depth: none, or each source's "
           "depth/ maps.");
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

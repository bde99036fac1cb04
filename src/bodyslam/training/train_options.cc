#include "bodyslam/training/train_options.h"

namespace bodyslam::training {

void CycleVoTrainConfig::Check() const {
  CheckSection("data", data);
  CheckSection("loss", loss);
  CheckSection("train", train);
  CheckSection("runtime", runtime);
  // The networks see data.crop x data.crop crops: check the architecture at that size, but report
  // a crop the architecture cannot take as a data.crop problem.
  cyclevo::NetworkOptions network = model;
  network.crop = data.crop;
  try {
    network.Check();
  } catch (const ConfigError& e) {
    if (e.key() == "crop") throw ConfigError("data.crop", e.problem());
    throw e.WithPrefix("model");
  }
  // The view-synthesis objective warps with the data's depth; the depth mode needs it.
  if (model.translate == cyclevo::Translate::kDepth)
    CheckOption(data.depth != DataDepth::kNone, "data.depth",
                "model.translate: depth warps with the frames' own depth: set data.depth: "
                "sequence (each source's depth/ maps)");
  // The depth head and its loss come together, and the loss needs the data's depth.
  CheckOption(model.depth_head == (loss.depth_weight > 0), "loss.depth_weight",
              model.depth_head ? "must be > 0 with model.depth_head: true (the head would learn "
                                 "nothing)"
                               : "needs model.depth_head: true");
  if (loss.depth_weight > 0)
    CheckOption(data.depth != DataDepth::kNone, "data.depth",
                "loss.depth_weight scores the depth head against the frames' own depth: set "
                "data.depth: sequence");
  if (loss.photometric_weight > 0)
    CheckOption(model.translate == cyclevo::Translate::kDepth, "loss.photometric_weight",
                Str("the view-synthesis loss needs model.translate: depth, got '",
                    NameOf(model.translate, cyclevo::kTranslateNames), "'"));
}

}  // namespace bodyslam::training

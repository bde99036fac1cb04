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
}

}  // namespace bodyslam::training

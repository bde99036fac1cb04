// Raw bytes as a checkpoint file: the zip container (caffe2's PyTorchStreamReader), the pickle in
// data.pkl and its storage records. Every rejection must be a bodyslam::Error.
#include <cstddef>
#include <cstdint>

#include "bodyslam/core/error.h"
#include "bodyslam/models/checkpoint/state_dict_reader.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = bodyslam::fuzz::WriteInput("input.pt", data, size);
  try {
    const auto tensors = bodyslam::checkpoint::ReadStateDict(path, "");
    for (const auto& [key, tensor] : tensors) (void)tensor.sum();  // touch every element
  } catch (const bodyslam::Error&) {
  }
  try {
    (void)bodyslam::checkpoint::ReadTopLevelKeys(path);
  } catch (const bodyslam::Error&) {
  }
  return 0;
}

// Reads PyTorch checkpoint files (`torch.save` zip archives) without Python.
//
// A `.pt` file written by `torch.save(obj, path)` (torch >= 1.6) is a zip archive holding
// `<prefix>/data.pkl` (a pickle of `obj`, protocol 2) and one record `<prefix>/data/<key>` per
// tensor storage. The prefix is whatever the writer chose (Python uses the file's stem, LibTorch
// `archive`). LibTorch 1.13's `torch::pickle_load` turns the `collections.OrderedDict` of a
// `state_dict()` into None, so this reader has its own small unpickler for the opcodes a state
// dict (and the usual `{"model": ..., "optimizer": ..., "epoch": ...}` wrapper) uses.
#pragma once

#include <ATen/core/Tensor.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace bodyslam::checkpoint {

// One state-dict entry: its dotted key and the tensor (on the CPU, with the stored dtype, sizes,
// strides and storage offset).
using NamedTensors = std::vector<std::pair<std::string, at::Tensor>>;

// Reads the state dict stored under `entry` of the top-level dict of `pt_file`, in stored order.
// `entry` empty: the top-level object itself is the state dict. Throws bodyslam::Error naming
// the file on anything unexpected: not a zip archive, truncated or corrupt records, an opcode or
// object this reader does not understand, a missing storage record, a missing `entry`, or a value
// that is not a tensor.
NamedTensors ReadStateDict(const std::filesystem::path& pt_file,
                           const std::string& entry = "model");

// The string keys of the top-level dict of `pt_file` (for messages and tools).
std::vector<std::string> ReadTopLevelKeys(const std::filesystem::path& pt_file);

}  // namespace bodyslam::checkpoint

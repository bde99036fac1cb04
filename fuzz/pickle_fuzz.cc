// The unpickler alone: the input is data.pkl inside a well-formed torch zip archive (written with
// caffe2's PyTorchStreamWriter, as torch.save does) that also holds storage records data/0 and
// data/1 (64 bytes each), so persistent ids, tensor views and state-dict checks are reachable.
#include <caffe2/serialize/inline_container.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/models/checkpoint/state_dict_reader.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string zip;
  {
    caffe2::serialize::PyTorchStreamWriter writer([&](const void* buf, size_t n) -> size_t {
      zip.append(static_cast<const char*>(buf), n);
      return n;
    });
    writer.writeRecord("data.pkl", data, size);
    std::vector<uint8_t> storage(64);
    for (size_t i = 0; i < storage.size(); ++i) storage[i] = static_cast<uint8_t>(i * 37);
    writer.writeRecord("data/0", storage.data(), storage.size());
    writer.writeRecord("data/1", storage.data(), storage.size());
    writer.writeEndOfFile();
  }
  const auto path = bodyslam::fuzz::WriteInput(
      "pickle.pt", reinterpret_cast<const uint8_t*>(zip.data()), zip.size());
  for (const char* entry : {"", "model"}) {
    try {
      const auto tensors = bodyslam::checkpoint::ReadStateDict(path, entry);
      for (const auto& [key, tensor] : tensors) (void)tensor.sum();  // touch every element
    } catch (const bodyslam::Error&) {
    }
  }
  return 0;
}

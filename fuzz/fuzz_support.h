// Shared by the fuzz targets: the readers under test take paths, so each input is written to a
// per-process file on a tmpfs (or the temp folder) first.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace bodyslam::fuzz {

// Writes `data` to a fixed per-process file named `name` (e.g. "input.pt") and returns its path.
std::filesystem::path WriteInput(const std::string& name, const uint8_t* data, size_t size);

// Quiets log::Info/Warn output once (readers warn on odd but accepted input).
void QuietLogs();

}  // namespace bodyslam::fuzz

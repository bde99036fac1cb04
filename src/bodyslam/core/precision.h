// The kernel precision of a network's CPU inference path (pose.precision, depth.zoe.precision,
// bench depth's precisions): fp32, or bf16 (bfloat16 operands, float accumulation; CPUs with
// AVX512-BF16).
#pragma once

#include "bodyslam/core/options.h"

namespace bodyslam {

enum class Precision { kFp32, kBf16 };
inline constexpr EnumName<Precision> kPrecisionNames[] = {{"fp32", Precision::kFp32},
                                                          {"bf16", Precision::kBf16}};

}  // namespace bodyslam

// The git commit this binary was built from (cmake/SourceCommit.cmake, refreshed at every
// build): a short hash, with "-dirty" when tracked files had uncommitted changes, or "unknown".
// Training checkpoints and exported pose files record it as their provenance.
#pragma once

namespace bodyslam {

const char* SourceCommit();

}  // namespace bodyslam

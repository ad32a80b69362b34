#pragma once
// In-process C++ timing of one grasp-DS tick (virtual object, box grasp points, both hands),
// called by `dshumanoid bench ds`.

#include <vector>

namespace dshumanoid {

/// Per-sample mean time [us] of one full grasp tick over `repeats` ticks, for `samples` samples.
std::vector<double> time_grasp_step(int samples, int repeats);

}  // namespace dshumanoid

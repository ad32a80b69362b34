#pragma once
// Trajectory metrics for learned DS (DTW distance); filled in by the metrics work of issue 6.
namespace dshumanoid {}

#include "dshumanoid/learn/trajectory_metrics.hpp"

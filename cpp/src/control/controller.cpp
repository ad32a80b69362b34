// The grasp controller (issue 5): one call per tick.

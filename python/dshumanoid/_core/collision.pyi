# filled by the collision work

# One candidate set tried with one strategy.
uint32 thumb_patch
uint32[] finger_patches     # one (2-feature set: both fingers on it) or two
uint8 strategy              # PlannedGrasp.STRATEGY_P1 or STRATEGY_P2
geometry_msgs/Vector3 approach_direction  # the way the palm moves (z_palm), planning frame; (0, 0, -1) top-down
bool success
string grasp_id             # the PlannedGrasp's id when successful
string failure_reason       # why not, when unsuccessful

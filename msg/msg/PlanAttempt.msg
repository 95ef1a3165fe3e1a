# One candidate set tried with one strategy.
uint32 thumb_patch
uint32[] finger_patches     # one (2-feature set: both fingers on it) or two
uint8 strategy              # PlannedGrasp.STRATEGY_P1 or STRATEGY_P2
bool success
string grasp_id             # the PlannedGrasp's id when successful
string failure_reason       # why not, when unsuccessful

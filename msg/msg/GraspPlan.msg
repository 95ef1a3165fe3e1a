# The plan for one pair of striper views: every surface patch, every candidate set tried with
# each strategy (with its result), and the grasps, best first. SI units throughout.
std_msgs/Header header                  # planning frame; stamp of the newer input cloud
builtin_interfaces/Time[] input_stamps  # the input clouds' stamps, one per view
string[] input_frames                   # the input clouds' frames, one per view
SurfacePatch[] patches
uint32 two_feature_sets
uint32 three_feature_sets
PlanAttempt[] attempts
PlannedGrasp[] grasps
StageTiming[] timings

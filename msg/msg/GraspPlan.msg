# The plan for one set of views: every surface patch, the objects they make up, every candidate
# set tried with each strategy (with its result), and the grasps, best first. SI units throughout.
std_msgs/Header header                  # planning frame; stamp of the newer input cloud
builtin_interfaces/Time[] input_stamps  # the input clouds' stamps, one per view
string[] input_frames                   # the input clouds' frames, one per view
SurfacePatch[] patches
SceneObject[] objects                   # what the patches above the support were split into
uint32 two_feature_sets
uint32 three_feature_sets
PlanAttempt[] attempts
PlannedGrasp[] grasps
StageTiming[] timings

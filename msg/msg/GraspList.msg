# The planned grasps of one plan as moveit_msgs/Grasp, best first: what MoveIt 2's pick
# pipelines and task executives consume. Each Grasp's id is the id of the PlannedGrasp it
# comes from in the GraspPlan with the same header, which holds everything else about it.
std_msgs/Header header                  # as the GraspPlan's
moveit_msgs/Grasp[] grasps

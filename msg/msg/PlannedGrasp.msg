# A planned, verified precision grasp (names follow moveit_msgs/Grasp where they mean the same).
uint8 STRATEGY_P1 = 1       # closure by the proximal joint ("clasping")
uint8 STRATEGY_P2 = 2       # closure by the middle and distal joints ("grabbing")

string id
uint8 strategy
uint32 object               # the SceneObject grasped; every contact lies on it
uint32 thumb_patch
uint32[] finger_patches     # finger_1's, finger_2's patch (equal for a 2-feature set)
geometry_msgs/PoseStamped wrist_pose    # the palm frame: x thumb -> fingers, z out of the palm
float64 aperture            # m, thumb tip to the fingertips' midpoint at the preshape
float64 abduction           # rad
float64 flexion             # rad, the preshape's flexion parameter theta0
trajectory_msgs/JointTrajectory pre_grasp_posture   # one point: the preshape
trajectory_msgs/JointTrajectory grasp_posture       # preshape to contact; last point = contact
DigitContact[] contacts     # thumb, finger_1, finger_2
float64 distance_variance   # m^2, of the projected preshape-to-contact distances
float64 min_friction_coefficient  # least mu for equilibrium in the aperture plane (the paper's)
float64 epsilon             # Ferrari-Canny epsilon (L1) in 3-D at planner.wrench_friction; 0: no force closure; NaN: not computed
float64 preshape_deviation  # rad, RMS closure angle
float64 height_shift        # m, aperture-plane shift verification needed
float64 quality             # ranking score in [0, 1]: the paper's, times epsilon/(epsilon+0.05) when planner.rank_by_epsilon (0: no 3-D closure)
geometry_msgs/Vector3 approach_direction   # unit, planning frame: +z_palm, the way the hand moves in
shape_msgs/Plane aperture_plane  # planning frame, ax + by + cz + d = 0 (m): (a, b, c) = approach_direction, through the contacts' centroid
float64 approach_distance   # m, how far back the collision-checked approach starts (0: not checked)

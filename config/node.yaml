# Parameters of `preshape node` (ROS 2 parameter file). Every one may be left out; these are
# the defaults. SI units. Use: preshape node --ros-args --params-file config/node.yaml
/**:
  ros__parameters:
    planning_frame: world
    cloud_topics: [/striper/view_a/points, /striper/view_b/points]
    # Depth cameras' sensor_msgs/Image topics (16UC1 mm or 32FC1 m), views after the clouds,
    # each with its CameraInfo on the sibling camera_info topic, e.g. [/camera/depth/image_rect_raw]
    depth_topics: []
    pair_tolerance: 0.05          # s, largest stamp difference within a pair of views
    plan_single_view: false       # plan a view alone when its partner comes too late
    max_points: 1048576           # clouds with more points are refused
    publish_best_grasp_joints: false  # the best grasp's preshape on ~/best_grasp/joint_states
    publish_best_grasp_tf: false      # its wrist on /tf as best_grasp_frame
    best_grasp_frame: preshape/best_grasp
    mode: continuous              # or on_request: plan only for ~/plan_grasps and ~/grasp_planning
    retreat_distance: 0.10        # m, moveit_msgs/Grasp.post_grasp_retreat: the lift off the support
    retreat_min_distance: 0.02    # m
    max_contact_force: 0.0        # N, moveit_msgs/Grasp.max_contact_force (0: no limit)
    service_mapping: enhanced     # or cyclone: how clients put request ids on the wire (their RMW)
    managed: false                # true: a lifecycle node, planning only once configured and activated
    hand:
      link_lengths: [0.045, 0.028, 0.020]
      thumb_base: [-0.030, 0.0, 0.0]
      finger_1_base: [0.030, 0.012, 0.0]
      finger_2_base: [0.030, -0.012, 0.0]
      fingertip_radius: 0.008
      leeway: 0.005
      link_radius: 0.0              # 0: the fingertip radius
      palm_box_min: [-0.038, -0.024, -0.025]
      palm_box_max: [0.038, 0.024, 0.0]
    planner:
      sampling_resolution: 0.001
      useful_decrease: 1.0e-6
      max_friction_coefficient: 1.0
      approach_distance: 0.10
      approach_clearance: 0.001       # m: links and palm keep this from the data on the approach
      clearance: 0.001
      squeeze_travel: 0.001           # m: no link of a closing digit comes this close to the table or a wall (the squeeze past contact)
      edge_margin: 0.00175
      boundary_overshoot: 0.00125
      collision_checks: true
      accessible_abduction: true      # false: only the abduction the finger normals ask for (the paper's)
      side_approaches: 4              # level approaches around each object besides top-down (0: top-down only, the paper's)
      axis_tilts: 1                   # tilts each side of vertical for aperture planes through a lying cylinder's axis (0: none)
      approach_axis: [0.0, 0.0, -1.0] # planning frame: approaches (the way the palm moves) within approach_cone of this
      approach_cone: 3.141592653589793  # rad, half-angle (pi: any approach; 0: approach_axis only, a fixed aperture plane)
      side_weight: 1.0                # a side grasp's quality is multiplied by this in the ranking
      wrench_friction: 0.5            # Coulomb friction the contacts count on, for each grasp's 3-D epsilon
      cone_edges: 4                   # edges of each friction pyramid for epsilon (3-16): holds the cone of 0.707 mu; 8: 0.924 mu, +6-12 ms a pair
      rank_by_epsilon: true           # quality x epsilon/(epsilon+0.05): no 3-D closure ranks last; false: the paper's ranking
    segmentation:
      window: 7
      residual_sigmas: 3.0
      decimation: 2                 # a depth camera's view grown on 2 × 2 blocks, finished per pixel (1: every pixel)
      wall_min_width: 0.30          # m: an upright plane on the support this wide ...
      wall_min_height: 0.20         # m: ... and this tall is a wall, which no part of the hand passes
    objects:
      selection: all                # all (every object, grasps ranked together), largest, or nearest
      point: [0.0, 0.0, 0.0]        # m, planning frame: what nearest measures from
      separation: 0.03              # m, objects further apart are always told apart
      min_height: 0.006             # m, points lower above the support belong to it
      max_hidden_width: 0.12        # m, two sides back to back with nothing seen between them this close are one object
      hidden_faces: true            # a box-like object gets the sides no view saw (one camera on a box); false: grasp only what was measured
      piece_radius: 0.02            # m, an object whose patches give no grasp is planned on discs of its measured surface this wide (0: never)
      piece_max_rms: 0.0005         # m, how closely a disc's quadric must fit its points

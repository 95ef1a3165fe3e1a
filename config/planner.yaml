# Preshape planner configuration: the hand model and the planner's parameters.
# SI units (metres, radians). Every field may be left out; these are the defaults.
hand:
  link_lengths: [0.045, 0.028, 0.020]   # proximal, middle, distal (m)
  thumb_base: [-0.030, 0.0, 0.0]        # palm frame (m)
  finger_1_base: [0.030, 0.012, 0.0]    # +y side
  finger_2_base: [0.030, -0.012, 0.0]   # -y side
  fingertip_radius: 0.008               # sphere at the distal link's end; the link is a capsule
  leeway: 0.005                         # wrist/object uncertainty, each side of the aperture
  joint_limits:                         # [min, max] rad
    proximal: [0.0, 1.5707963267948966]
    middle: [0.0, 1.5707963267948966]
    distal: [0.0, 1.5707963267948966]
    abduction: [0.0, 1.5]
  link_radius: 0.0                      # proximal and middle capsules (m); 0: fingertip_radius
  palm_box_min: [-0.038, -0.024, -0.025]  # the palm box, palm frame (m): behind the palm plane
  palm_box_max: [0.038, 0.024, 0.0]
planner:
  sampling_resolution: 0.001            # thumb-tip sample spacing (m)
  useful_decrease: 1.0e-6               # variance decrease worth moving off centre (m^2)
  min_feature_area: 5.0e-5              # m^2: smaller patches are fragments, not faces
  min_feature_width: 0.0                # m, besides 2 (edge_margin + boundary_overshoot)
  max_normal_tilt: 0.5235987755982988   # 30 deg from horizontal
  max_opposition_angle: 1.3089969389957472  # 75 deg
  max_friction_coefficient: 1.0
  max_height_shift: 0.02                # verification shifts the aperture plane by up to this (m)
  height_shift_step: 0.0                # 0: the sampling resolution
  sweep_step: 0.008726646259971648      # 0.5 deg
  trajectory_points: 11
  approach_distance: 0.10               # the checked approach starts this far back along -z_palm (m)
  approach_clearance: 0.001             # ... keeping this from everything measured above the table (m)
  clearance: 0.001                      # at the final posture only contacting distal links nearer (m)
  edge_margin: 0.00175                  # contacts this far from their face's true edges (m) ...
  boundary_overshoot: 0.00125           # ... which segmented boundaries overshoot by up to this (m)
  min_contact_points: 3                 # measured points of its patch a contact needs ...
  contact_footprint: 0.004              # ... within this radius (m)
  max_normal_error: 0.04363323129985824 # 2.5 deg: a contact's fitted surface tilted against the points there
  fit_candidates: 8                     # thumb positions tried, best first, when a grasp collides
  collision_checks: true                # false, edge_margin and boundary_overshoot 0: the paper's
  side_approaches: 4                    # level approaches around each object besides top-down (0: the paper's)
  axis_tilts: 1                         # aperture planes through a lying cylinder's axis, this many each side of vertical
  accessible_abduction: true            # false: only the abduction the finger normals ask for (the paper's)
objects:
  selection: all                        # all (ranked together), largest, or nearest to point
  point: [0.0, 0.0, 0.0]                # planning frame (m), for nearest
  separation: 0.03                      # objects further apart are always told apart (m)
  min_height: 0.006                     # points lower above the support belong to it (m)
  max_hidden_width: 0.12                # two sides back to back, nothing seen between, this close: one object (m)
  hidden_faces: true                    # a box-like object gets the sides no view saw (false: grasp only what was measured)
  piece_radius: 0.02                    # no grasp on its patches: plan on discs of measured surface this wide (m; 0: never)
  piece_max_rms: 0.0005                 # a disc's quadric fits its points this closely (m)

# The paper's assumptions (Wren & Fisher): exact positioning, so contacts may lie right at a
# face's edge, and no collision checking ("all the grasps planned are feasible" on its objects).
# The defaults check every grasp instead (README, Validity), and plan from the side and along
# lying cylinders as well as from above. Use: --config config/paper.yaml
planner:
  min_feature_area: 2.5e-4              # a fingertip's area, 16 x 16 mm
  min_feature_width: 0.016              # a fingertip's diameter
  side_approaches: 0                    # top-down only
  axis_tilts: 0
  edge_margin: 0.0
  boundary_overshoot: 0.0
  collision_checks: false
  squeeze_travel: 0.0                   # exact positioning: no squeeze past the contact
  approach_clearance: 0.0               # ... and no clearance on the approach
  accessible_abduction: false          # the abduction the finger features' normals ask for
  rank_by_epsilon: false                # the paper's ranking (mu in the aperture plane, variance, closure angle)
objects:
  piece_radius: 0.0                     # plan on segmented patches only
  hidden_faces: false                   # no sides inferred: the paper's striper sees what it grasps

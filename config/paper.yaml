# The paper's assumptions (Wren & Fisher): exact positioning, so contacts may lie right at a
# face's edge, and no collision checking ("all the grasps planned are feasible" on its objects).
# The defaults check every grasp instead (README, Validity). Use: --config config/paper.yaml
planner:
  edge_margin: 0.0
  boundary_overshoot: 0.0
  collision_checks: false

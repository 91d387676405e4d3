# a_star_mpc_planner default parameters. One section per node; '/**/' matches any namespace,
# so `-r __ns:=/robot1` works with this file unchanged.
# Every value here equals the dataclass default in the code (checked by the tests).
# Descriptions and ranges: `ros2 param describe /mpc_node <name>` or docs/.

/**/mpc_node:
  ros__parameters:
    # controller: which tracker runs, and how often
    mpc_mode: contouring
    mpc_rate_hz: 10.0
    # goal: tolerances and the goal-heading ramp (spec section 4)
    require_goal_heading: false
    goal_align_start_dist: 1.0
    goal_xy_tolerance: 0.1
    goal_yaw_tolerance: 0.15
    align_yaw_gain: 1.5
    # input timeouts [s]: past these the node is STOPPED and holds zero
    odom_timeout: 0.5
    path_timeout: 2.0
    obstacle_timeout: 1.0
    require_obstacle_data: false
    # safety: obstacle inside the robot, soft-hold after failed solves
    robot_radius: 0.2
    soft_hold_decay: 0.6
    soft_hold_cycles: 3
    # adaptive vx_max from the failure rate of the last adaptive_window solves
    adaptive_window: 20
    adaptive_fail_rate_high: 0.3
    adaptive_fail_rate_low: 0.05
    adaptive_vx_shrink: 0.9
    adaptive_vx_grow: 1.05
    adaptive_vx_floor_ratio: 0.3
    # diagnostics: solve-time percentile window
    diagnostics_window: 100
    # interface: topics (relative, so a namespace works) and the cmd_vel type
    use_twist_stamped: false
    odom_topic: odom
    path_topic: a_star/path
    obstacles_topic: obstacles
    scan_topic: ''
    goal_topic: goal_pose
    estop_topic: mpc/estop
    cmd_vel_topic: mpc/cmd_vel
    predicted_path_topic: mpc/predicted_path
    markers_topic: mpc/markers
    diagnostics_topic: mpc/diagnostics
    state_topic: navigation/state

/**/a_star_node:
  ros__parameters:
    # costmap: lethal core (robot_radius, from any point of a cell), soft band beyond it,
    # and how map values count (see docs/A_STAR_PLANNER.md)
    robot_radius: 0.2
    inflation_radius: 0.5
    obstacle_cost_weight: 3.0
    occupied_threshold: 65
    unknown_is_obstacle: false
    unknown_cost: 1.0
    # planner: hard cases (start/goal inside obstacles) and path post-processing
    goal_tolerance: 0.3
    start_escape_radius: 1.0
    path_spacing: 0.1
    shortcut: true
    smoothing_radius: 0.4
    # replanning: periodic rate [Hz]; live obstacle points older than obstacle_timeout [s]
    # are forgotten
    replan_rate_hz: 1.0
    obstacle_timeout: 1.0
    # interface: topics (relative, so a namespace works; read-only at run time)
    map_topic: map
    odom_topic: odom
    goal_topic: goal_pose
    obstacles_topic: obstacles
    path_topic: a_star/path
    costmap_topic: a_star/costmap
    state_topic: a_star/state
    diagnostics_topic: a_star/diagnostics


/**/sim_node:
  ros__parameters: {}

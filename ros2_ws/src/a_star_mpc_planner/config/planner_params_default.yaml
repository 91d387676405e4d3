# a_star_mpc_planner default parameters. One section per node; '/**/' matches any namespace,
# so `-r __ns:=/robot1` works with this file unchanged.
# Every value here equals the dataclass default in the code (checked by the tests).
# Descriptions and ranges: `ros2 param describe /mpc_node <name>` or docs/.

/**/mpc_node:
  ros__parameters: {}

/**/a_star_node:
  ros__parameters: {}

/**/sim_node:
  ros__parameters: {}

"""The two trackers (MPCC and tracking MPC) and their shared parts; numpy + casadi, no ROS."""

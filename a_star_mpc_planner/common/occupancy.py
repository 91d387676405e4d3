"""The occupancy values of a ``nav_msgs/OccupancyGrid`` cell (and a map_server map)."""

OCCUPIED = 100      # at or above this a cell is occupied (static structure)
FREE = 0
UNKNOWN = -1

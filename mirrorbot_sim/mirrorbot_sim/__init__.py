"""MirrorBot simulated arena (ROS-free core) and its ROS 2 node."""

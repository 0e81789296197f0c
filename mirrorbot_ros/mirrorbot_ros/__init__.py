"""MirrorBot ROS 2 layer: everything that touches rclpy, rosbags or mcap."""

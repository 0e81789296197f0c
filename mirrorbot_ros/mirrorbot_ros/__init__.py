# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""MirrorBot ROS 2 layer: everything that touches rclpy, rosbags or mcap."""

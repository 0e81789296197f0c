# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""MirrorBot simulated arena (ROS-free core) and its ROS 2 node."""

# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""MirrorBot student: codes, models, evaluation, bags and figures (ROS-free core plus nodes)."""

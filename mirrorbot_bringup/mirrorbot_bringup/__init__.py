# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""MirrorBot bringup: launch files for the system and a classroom, and their shared pieces."""

# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""MirrorBot teacher: the go, pick and lift behaviours, the loop, and the nodes."""

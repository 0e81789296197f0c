"""MirrorBot student: codes, models, evaluation, bags and figures (ROS-free core plus nodes)."""

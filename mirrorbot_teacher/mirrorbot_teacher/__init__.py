"""MirrorBot teacher: the go, pick and lift behaviours, the loop, and the nodes."""

"""Diff-drive servo simulator (dead zone, saturation) and the slow position-sensor gate."""

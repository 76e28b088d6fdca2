"""Differential-drive servo simulator with dead zone and saturation, and the slow position-sensor gate."""

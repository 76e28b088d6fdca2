"""Pure-pursuit path tracking for a differential-drive robot."""

"""Pure-pursuit path tracking for a differential-drive robot, with a forward-only progress index."""

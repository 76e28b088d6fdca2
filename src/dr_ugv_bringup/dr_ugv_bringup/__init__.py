"""Bring-up for dr-ugv: scenario runner, MCAP recorder, bag analysis and the dr-ugv command line."""

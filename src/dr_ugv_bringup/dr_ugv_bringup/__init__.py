"""dr-ugv bring-up: scenario runner, MCAP recorder, bag analysis, the dr-ugv CLI."""

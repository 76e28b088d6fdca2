"""dr-ugv bring-up: the node table (stack), launch files, configuration, scenarios and studies."""

"""dr-ugv experiments: scenarios, the node graph and its runner, offline and batched runs, runs on Dask,
the robustness study and the dr-ugv command line."""

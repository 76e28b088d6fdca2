"""The robustness study (``dr-ugv study``): where does MBDR beat IC? A study file names a base scenario and
axes (model error, N, sensor losses, disturbance, saturation, seeds); each point gets the analysis of its
wheel loop and an H-path run of the offline runner; the table, maps and report answer the paper's claim.

Modules: :mod:`.spec` (the study file, its points), :mod:`.evaluate` (one point), :mod:`.engine` (the
points on Dask distributed, cached by content hash), :mod:`.outputs` (table, maps, report). No ROS.
"""

"""The ROS 2 layer every dr-ugv node shares (the interface table, QoS, parameters, executor)."""

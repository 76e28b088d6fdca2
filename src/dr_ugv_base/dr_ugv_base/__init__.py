"""The ROS-free base under every dr-ugv package: errors, physical limits, installed data, strict YAML."""

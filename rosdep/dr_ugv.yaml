# rosdep keys that dr-ugv needs and rosdistro does not define for Jazzy (rosdep/base.yaml, python.yaml):
# each a pip package, pinned in requirements.txt. Add this source once:
#   echo "yaml file://$PWD/rosdep/dr_ugv.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-dr-ugv.list && rosdep update
python3-dask-pip:
  debian: {pip: {packages: [dask]}}
  ubuntu: {pip: {packages: [dask]}}
python3-distributed-pip:
  debian: {pip: {packages: [distributed]}}
  ubuntu: {pip: {packages: [distributed]}}
python3-lz4-pip:
  debian: {pip: {packages: [lz4]}}
  ubuntu: {pip: {packages: [lz4]}}
python3-mcap-pip:
  debian: {pip: {packages: [mcap]}}
  ubuntu: {pip: {packages: [mcap]}}
python3-pyarrow-pip:
  debian: {pip: {packages: [pyarrow]}}
  ubuntu: {pip: {packages: [pyarrow]}}
python3-zstandard-pip:
  debian: {pip: {packages: [zstandard]}}
  ubuntu: {pip: {packages: [zstandard]}}

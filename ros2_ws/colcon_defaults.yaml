# colcon defaults for this workspace: the packages live in ../src; outputs stay here (git-ignored).
build:
  base-paths: ["../src"]
  build-base: build
  install-base: install
  symlink-install: true
test:
  base-paths: ["../src"]
  build-base: build
  install-base: install

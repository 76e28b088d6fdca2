"""Installed data of the dr-ugv packages, found as on any ROS 2 install: through the ament index.

Parameter files, paths, scenarios, loop files and the DDS profile are installed under
``share/<package>/`` by colcon (``setup.py`` ``data_files``); ``AMENT_PREFIX_PATH`` says where the installs
are (``source install/setup.bash`` sets it; here the venv's ``dr_ugv_workspace.pth`` does). A file named
``package://<package>/<relative path>`` is such an installed file; any other relative path is the
user's, relative to where the user is (or to ``base``).
"""
from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix, get_package_share_directory

__all__ = ['PACKAGE_URL', 'share', 'resolve', 'executable']

PACKAGE_URL = 'package://'


def share(package: str) -> Path:
    """``share/<package>`` of the install; ValueError naming the package when it is not installed."""
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError):
        raise ValueError(f'package {package!r} is not installed where AMENT_PREFIX_PATH points (on a ROS 2 '
                         'install: source install/setup.bash; here: ./scripts/setup.sh)') from None


def resolve(name: str | Path, base: Path | None = None) -> Path:
    """The file ``name`` names: ``package://pkg/rel`` in pkg's share, a relative path against ``base``
    (default: the working directory), an absolute one as it is."""
    text = str(name)
    if text.startswith(PACKAGE_URL):
        package, _, rel = text[len(PACKAGE_URL):].partition('/')
        if not package or not rel:
            raise ValueError(f'{text!r}: expected package://<package>/<path>')
        return share(package) / rel
    path = Path(text).expanduser()
    return path if path.is_absolute() or base is None else base / path


def executable(package: str, name: str) -> Path:
    """``lib/<package>/<name>`` of the install, where ``ros2 run package name`` finds it."""
    try:
        return Path(get_package_prefix(package)) / 'lib' / package / name
    except (PackageNotFoundError, OSError):
        raise ValueError(f'package {package!r} is not installed where AMENT_PREFIX_PATH points (on a ROS 2 '
                         'install: source install/setup.bash; here: ./scripts/setup.sh)') from None

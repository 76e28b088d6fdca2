"""What a run's result depends on, as one hash: the resolved scenario with the contents of the files it
names, and the source and installed data of every package that computes the run. Written into each bag
(custom data ``run_key``), so that a compare resumes by content, never by a version string. No ROS import.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
from pathlib import Path

from dr_ugv_base.share import share
from dr_ugv_experiments.scenario import Scenario

__all__ = ['PACKAGES', 'SHARED', 'code_hash', 'run_key']

# The packages whose code or installed data (config, DDS profile, paths, loops) make a run's messages.
PACKAGES = ('dr_ugv_base', 'dr_ugv_ros', 'dr_ugv_control', 'dr_ugv_sim', 'dr_ugv_pursuit', 'dr_ugv_bag',
            'dr_ugv_analysis', 'dr_ugv_bringup', 'dr_ugv_experiments')
# Their installed folders that a run reads (the nodes' parameter files, the lockstep DDS profile, loops)
SHARED = ('config', 'dds', 'loops')


def _files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob('*') if p.is_file() and '__pycache__' not in p.parts
                  and not p.name.endswith('.pyc'))


@functools.cache
def code_hash() -> str:
    """sha256 over every source file of :data:`PACKAGES` and their installed :data:`SHARED` folders (names
    and contents), once per process."""
    h = hashlib.sha256()
    for package in PACKAGES:
        roots = [Path(p) for p in importlib.util.find_spec(package).submodule_search_locations]
        roots += [share(package) / folder for folder in SHARED if (share(package) / folder).is_dir()]
        for root in roots:
            for f in _files(root):
                h.update(f'{package}:{f.relative_to(root)}\0'.encode())
                h.update(f.read_bytes())
    return h.hexdigest()


def run_key(scn: Scenario) -> str:
    """sha256 of the run's resolved scenario (but its ``compare`` grid, which no run reads), of the path
    file's contents, and of :func:`code_hash`."""
    h = hashlib.sha256()
    data = {k: v for k, v in scn.data.items() if k != 'compare'}
    h.update(json.dumps(data, sort_keys=True, default=str).encode())
    try:
        h.update(scn.path_file.read_bytes())
    except OSError as exc:          # the run will say so (its planner cannot read the path): no match then
        h.update(f'unreadable: {exc.strerror}'.encode())
    h.update(code_hash().encode())
    return h.hexdigest()

"""The set-up's workspace steps (run by scripts/setup.sh with the venv's Python; no project import).

``fix-cmake``: the pip rosidl wheels' exported CMake files name the wheel builder's include folders
(``/opt/python/cp311-cp311/include/python3.11`` and its numpy's); an interface package does not configure
until they name this interpreter's. Rewrites them in the venv, checks that every folder named exists, and
says so in one line when it changed anything.

``stand-ins``: prints the stand-in interface packages (ros2_ws/stand_ins) that the system lacks, the ones
to build; removes the build and install of a stand-in that the system now has, so that it never shadows it.

``pth ROOT PKG...``: writes the venv's ``dr_ugv_workspace.pth``, which finds the workspace's installs as
``source install/setup.bash`` would: AMENT_PREFIX_PATH names them, the interface packages' Python modules
are on sys.path and their libraries on LD_LIBRARY_PATH before the ROS wheels' bootstrapper re-executes
Python with it (the .pth files run in name order: ``dr_`` before ``ros_``).
"""
from __future__ import annotations

import glob
import os
import re
import shutil
import sys
import sysconfig
from pathlib import Path

PY = f'python{sys.version_info.major}.{sys.version_info.minor}'
SHARE = Path(sys.prefix) / 'share'
STAND_INS = Path(__file__).resolve().parent.parent / 'ros2_ws' / 'stand_ins'
INCLUDES = re.compile(r'INTERFACE_INCLUDE_DIRECTORIES "([^"]*)"')


def _this_interpreter(folder: str) -> str:
    """The folder of this interpreter that plays the part of the wheel builder's ``folder``."""
    if folder.endswith(os.path.join('include', PY)):
        return sysconfig.get_paths()['include']
    if folder.endswith(os.path.join('numpy', '_core', 'include')):
        import numpy
        return numpy.get_include()
    return folder


def fix_cmake() -> int:
    changed, missing = [], []
    for path in sorted(SHARE.glob('*/cmake/*.cmake')):
        text = path.read_text()
        fixed = INCLUDES.sub(lambda m: 'INTERFACE_INCLUDE_DIRECTORIES "{}"'.format(
            ';'.join(_this_interpreter(f) for f in m.group(1).split(';'))), text)
        if fixed != text:
            path.write_text(fixed)
            changed.append(path)
        missing += [(path, f) for m in INCLUDES.finditer(fixed) for f in m.group(1).split(';')
                    if f and not f.startswith('$') and not os.path.isdir(f)]
    for path, folder in missing:
        print(f'setup: {path} names {folder}, which does not exist', file=sys.stderr)
    if changed:
        print(f'setup: {len(changed)} CMake files of the pip rosidl wheels now name this interpreter\'s '
              f'include folders ({sysconfig.get_paths()["include"]} and its numpy\'s)', file=sys.stderr)
    return 1 if missing else 0


def _system_has(package: str, own: Path) -> bool:
    """``package`` is in an ament prefix other than the workspace's own install (or in the venv)."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return any(Path(p, 'share', 'ament_index', 'resource_index', 'packages', package).exists()
               for p in [*prefixes, sys.prefix] if own not in Path(p).resolve().parents)


def stand_ins(workspace: str) -> int:
    ws = Path(workspace).resolve()
    needed = []
    for pkg in sorted(p.name for p in STAND_INS.iterdir() if (p / 'package.xml').exists()):
        if not _system_has(pkg, ws / 'install'):
            needed.append(pkg)
            continue
        for stale in (ws / 'install' / pkg, ws / 'build' / pkg):
            if stale.exists():
                shutil.rmtree(stale)
                print(f'setup: removed the stand-in {pkg} from {stale.parent}: the system has it',
                      file=sys.stderr)
    print(' '.join(needed))
    return 0


def write_pth(install: str, packages: list[str]) -> int:
    prefixes = [os.path.join(install, p) for p in packages]
    # interface packages: generated modules and their libraries (the Python ones are installed editable)
    interfaces = [p for p in prefixes if glob.glob(os.path.join(p, 'lib', '*.so'))]
    modules = [os.path.join(p, 'lib', PY, 'site-packages') for p in interfaces]
    libs = [os.path.join(p, 'lib') for p in interfaces]
    line = ("import os; os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(dict.fromkeys("
            f"{os.pathsep.join(prefixes)!r}.split(os.pathsep) + "
            "[p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]))")
    if libs:
        line += ("; os.environ['LD_LIBRARY_PATH'] = os.pathsep.join(dict.fromkeys("
                 f"{os.pathsep.join(libs)!r}.split(os.pathsep) + "
                 "[p for p in os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if p]))")
    with open(os.path.join(sysconfig.get_paths()['purelib'], 'dr_ugv_workspace.pth'), 'w') as f:
        f.write(''.join(d + '\n' for d in modules) + line + '\n')
    return 0


if __name__ == '__main__':
    step, args = sys.argv[1], sys.argv[2:]
    if step == 'fix-cmake':
        sys.exit(fix_cmake())
    if step == 'stand-ins':
        sys.exit(stand_ins(*args))
    if step == 'pth':
        sys.exit(write_pth(args[0], args[1:]))
    sys.exit(f'setup_workspace: unknown step {step!r}')

"""Every package declares, in its package.xml, every ROS package and Python library its code imports, and
nothing it does not: `rosdep install --from-paths src` then gives a robot all that the nodes need."""
import ast
import sys
import xml.etree.ElementTree as ET

import pytest

from dr_ugv_ros.interfaces import TOPICS

from conftest import ROOT

PACKAGES = tuple(sorted(p.parent.name for p in (ROOT / 'src').glob('*/setup.py')))
# Interface packages (ament_cmake, rosidl): their definitions name the message packages they stand on.
INTERFACES = tuple(sorted(p.parent.name for p in (ROOT / 'src').glob('*/msg')))
# rosdep keys of the Python libraries: rosdistro's for Jazzy where it has one, else this repository's rosdep
# source (rosdep/dr_ugv.yaml; test_rosdep checks both).
PYTHON_KEYS = {'yaml': 'python3-yaml', 'numpy': 'python3-numpy', 'scipy': 'python3-scipy',
               'matplotlib': 'python3-matplotlib', 'lz4': 'python3-lz4-pip',
               'zstandard': 'python3-zstandard-pip',
               'control': 'python-control-pip', 'mcap': 'python3-mcap-pip', 'rosbags': 'python3-rosbags-pip',
               'dask': 'python3-dask-pip', 'distributed': 'python3-distributed-pip', 'tqdm': 'python3-tqdm',
               'pyarrow': 'python3-pyarrow-pip'}


def imported(package: str) -> set[str]:
    """Top-level modules imported anywhere in the package's Python files (its module and launch files)."""
    out = set()
    for f in (ROOT / 'src' / package).rglob('*.py'):
        if 'setup.py' == f.name:
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                out |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                out.add(node.module.split('.')[0])
    return out - set(sys.stdlib_module_names) - {package, '__future__'}


def declared(package: str) -> set[str]:
    root = ET.parse(ROOT / 'src' / package / 'package.xml').getroot()
    return {e.text for e in root if e.tag in ('depend', 'exec_depend')}


# The bag library loads the message classes of the interface table by name (rosio.topic_types).
LOADED = {'dr_ugv_bag': {t.type.split('/')[0] for t in TOPICS}}


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_declares_exactly_what_the_code_imports(package):
    needed = {PYTHON_KEYS.get(m, m) for m in imported(package)} | LOADED.get(package, set())
    assert needed - declared(package) == set(), 'imported but not declared'
    assert declared(package) - needed == set(), 'declared but not imported'


def referenced(package: str) -> set[str]:
    """The packages of the types its definitions use (``pkg/Type`` fields)."""
    return {line.split()[0].split('/')[0] for f in (ROOT / 'src' / package / 'msg').glob('*.msg')
            for line in f.read_text().splitlines() if '/' in line.split('#')[0]}


@pytest.mark.parametrize('package', INTERFACES)
def test_an_interface_package_declares_the_packages_its_definitions_use(package):
    assert declared(package) == referenced(package) | {'rosidl_default_runtime'}
    every = {p.parent.name for p in (ROOT / 'src').glob('*/package.xml')}
    assert set(INTERFACES) | set(PACKAGES) == every

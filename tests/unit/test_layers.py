"""The layers: the packages depend on each other in one direction (their package.xml, which test_package_xml
holds to their imports, form no cycle); the cores import no ROS; the nodes import no python-control, scipy or
matplotlib (so that they start in a fraction of a second)."""
import graphlib
import json
import pkgutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import ROOT

# Packages whose every module but the nodes is ROS-free.
CORE_PACKAGES = ('dr_ugv_base', 'dr_ugv_control', 'dr_ugv_sim', 'dr_ugv_pursuit', 'dr_ugv_analysis')
# The modules of the other packages that work on files and arrays only (the rest run or talk to nodes).
FILE_MODULES = ('dr_ugv_bag', 'dr_ugv_bag.stamps', 'dr_ugv_bag.verify', 'dr_ugv_bag.comparison',
                'dr_ugv_bringup.stack', 'dr_ugv_experiments.scenario',
                'dr_ugv_experiments.offline', 'dr_ugv_experiments.batch', 'dr_ugv_experiments.fingerprint',
                'dr_ugv_experiments.study.spec', 'dr_ugv_experiments.study.evaluate', 'dr_ugv_ros.interfaces')
NODES = ('dr_ugv_control.nodes.wheel_controller', 'dr_ugv_control.nodes.cmd_vel_bridge',
         'dr_ugv_sim.nodes.diff_drive_sim', 'dr_ugv_sim.nodes.sensor_gate', 'dr_ugv_pursuit.nodes.planner',
         'dr_ugv_bag.nodes.recorder')


def loaded_after_import(modules: list[str]) -> set[str]:
    """The top-level packages in sys.modules of a fresh interpreter after importing ``modules``."""
    code = (f'import importlib, json, sys\nfor m in {modules!r}: importlib.import_module(m)\n'
            'print(json.dumps(sorted({k.split(".")[0] for k in sys.modules})))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True, cwd=ROOT)
    return set(json.loads(out.stdout.splitlines()[-1]))


def core_modules() -> list[str]:
    out = list(FILE_MODULES)
    for package in CORE_PACKAGES:
        path = ROOT / 'src' / package / package
        out += [f'{package}.{m.name}' for m in pkgutil.iter_modules([str(path)]) if m.name != 'nodes']
    return out


def test_the_cores_import_no_ros():
    modules = core_modules()
    assert 'dr_ugv_control.synthesis' in modules and 'dr_ugv_analysis.run' in modules
    assert {'rclpy', 'rosidl_runtime_py', 'rpyutils'} & loaded_after_import(modules) == set()


def project_depends() -> dict[str, set[str]]:
    """Each package of src/ and the packages of src/ its package.xml names."""
    found = {p.parent.name: p for p in (ROOT / 'src').glob('*/package.xml')}
    return {name: {e.text for e in ET.parse(p).getroot() if e.tag in ('depend', 'exec_depend')} & set(found)
            for name, p in found.items()}


def test_the_packages_depend_on_each_other_in_one_direction():
    depends = project_depends()
    order = list(graphlib.TopologicalSorter(depends).static_order())       # CycleError on a cycle
    assert order.index('dr_ugv_base') < order.index('dr_ugv_ros') < order.index('dr_ugv_control')
    assert depends['dr_ugv_base'] == set()                                 # the base stands on nothing
    assert depends['dr_ugv_bringup'] <= {'dr_ugv_base', 'dr_ugv_ros'}     # data and the node table only
    assert 'dr_ugv_experiments' not in set().union(*depends.values())      # nothing is built on the runners


@pytest.mark.parametrize('node', NODES)
def test_a_node_imports_no_python_control_scipy_or_matplotlib(node):
    assert {'control', 'scipy', 'matplotlib'} & loaded_after_import([node]) == set()



def test_a_run_key_hashes_the_code_of_every_package():
    """A new package's code is part of every run's key (resume, the study's cache) from its first commit."""
    from dr_ugv_experiments.fingerprint import PACKAGES
    assert set(PACKAGES) == set(project_depends())

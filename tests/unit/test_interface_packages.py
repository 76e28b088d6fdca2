"""The interface packages the set-up builds (ros2_ws/stand_ins): type hashes against an independent
implementation (rosbags' RIHS01 and its Jazzy type store), built only where the system lacks the package,
and the set-up's fix of the pip wheels' CMake files."""
import importlib.util
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy
import pytest
from ament_index_python.packages import get_package_share_directory
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg
from typehashes import rosidl_hashes

from dr_ugv_bag.types import typestore

from conftest import ROOT

SCRIPT = ROOT / 'scripts' / 'setup_workspace.py'


@pytest.mark.parametrize('name', ['TFMessage', 'TF2Error'])
def test_tf2_msgs_has_the_type_hashes_of_jazzys(name):
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert rosidl_hashes('tf2_msgs', 'msg', name)[f'tf2_msgs/msg/{name}'] == \
        jazzy.hash_rihs01(f'tf2_msgs/msg/{name}')


OWN = sorted(p.stem for p in (ROOT / 'src' / 'dr_ugv_msgs' / 'msg').glob('*.msg'))


@pytest.mark.parametrize('name', OWN)
def test_the_stacks_messages_have_one_hash_in_rosidl_and_in_the_bags_type_store(name):
    """What the nodes announce on the graph (rosidl's, at the build) is what a bag's schema says (the bag
    library's type store, from the installed definitions, by rosbags)."""
    msgtype = f'dr_ugv_msgs/msg/{name}'
    assert rosidl_hashes('dr_ugv_msgs', 'msg', name)[msgtype] == typestore().hash_rihs01(msgtype)
    installed = Path(get_package_share_directory('dr_ugv_msgs'), 'msg')
    assert sorted(p.stem for p in installed.glob('*.msg')) == OWN


def test_follow_path_hashes_are_those_of_its_definition():
    """rosidl's hashes of the action's parts equal rosbags' of the installed definition (which is Nav2's
    jazzy nav2_msgs/action/FollowPath.action, field for field)."""
    share = Path(get_package_share_directory('nav2_msgs'))
    goal, result, feedback = (share / 'action' / 'FollowPath.action').read_text().split('\n---\n')
    store = get_typestore(Stores.ROS2_JAZZY)
    prefix = 'nav2_msgs/action/FollowPath_'
    for part, text in (('Goal', goal), ('Result', result), ('Feedback', feedback)):
        store.register(get_types_from_msg(text, prefix + part))
    store.register(get_types_from_msg(f'unique_identifier_msgs/UUID goal_id\n{prefix}Feedback feedback',
                                      prefix + 'FeedbackMessage'))
    built = rosidl_hashes('nav2_msgs', 'action', 'FollowPath')
    for part in ('Goal', 'Result', 'Feedback', 'FeedbackMessage'):
        assert built[prefix + part] == store.hash_rihs01(prefix + part), part
    fields = [f for f, _ in store.fielddefs[prefix + 'Goal'][1]]
    assert fields == ['path', 'controller_id', 'goal_checker_id', 'progress_checker_id']


def stand_ins(workspace: Path, prefixes: list[Path]) -> subprocess.CompletedProcess:
    env = {**os.environ, 'AMENT_PREFIX_PATH': os.pathsep.join(map(str, prefixes))}
    # -S: without the venv's .pth files, which name this checkout's own installs
    return subprocess.run([sys.executable, '-S', str(SCRIPT), 'stand-ins', str(workspace)], env=env,
                          capture_output=True, text=True, check=True)


def test_a_stand_in_is_built_only_where_the_system_lacks_the_package(tmp_path):
    ws = tmp_path / 'ws'
    assert stand_ins(ws, []).stdout.split() == ['nav2_msgs', 'tf2_msgs']
    # a full install: /opt/ros/jazzy has tf2_msgs; the stand-in built before goes, so as not to shadow it
    system = tmp_path / 'opt_ros_jazzy'
    (system / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (system / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'tf2_msgs').touch()
    (ws / 'install' / 'tf2_msgs' / 'lib').mkdir(parents=True)
    (ws / 'build' / 'tf2_msgs').mkdir(parents=True)
    out = stand_ins(ws, [system, ws / 'install' / 'tf2_msgs'])
    assert out.stdout.split() == ['nav2_msgs']
    assert not (ws / 'install' / 'tf2_msgs').exists() and not (ws / 'build' / 'tf2_msgs').exists()
    assert 'removed the stand-in tf2_msgs' in out.stderr
    # the workspace's own install does not count as the system's
    own = ws / 'install' / 'nav2_msgs' / 'share' / 'ament_index' / 'resource_index' / 'packages'
    own.mkdir(parents=True)
    (own / 'nav2_msgs').touch()
    assert stand_ins(ws, [system, ws / 'install' / 'nav2_msgs']).stdout.split() == ['nav2_msgs']


def test_the_wheels_cmake_files_are_made_to_name_this_interpreters_includes(tmp_path, monkeypatch, capsys):
    spec = importlib.util.spec_from_file_location('setup_workspace', SCRIPT)
    setup = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(setup)
    exported = tmp_path / 'share' / 'std_msgs' / 'cmake' / 'export_std_msgs__generator_pyExport.cmake'
    exported.parent.mkdir(parents=True)
    builder = ('/opt/python/cp311-cp311/include/python3.11;'
               '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include')
    exported.write_text(f'set_target_properties(x PROPERTIES\n'
                        f'  INTERFACE_INCLUDE_DIRECTORIES "{builder}"\n)\n')
    monkeypatch.setattr(setup, 'SHARE', tmp_path / 'share')
    include = sysconfig.get_paths()['include']
    assert setup.fix_cmake() == 0
    assert f'INTERFACE_INCLUDE_DIRECTORIES "{include};{numpy.get_include()}"' in exported.read_text()
    assert '1 CMake files' in capsys.readouterr().err
    assert setup.fix_cmake() == 0 and capsys.readouterr().err == ''        # idempotent, and silent then
    exported.write_text('  INTERFACE_INCLUDE_DIRECTORIES "/nowhere/include"\n')
    assert setup.fix_cmake() == 1 and '/nowhere/include, which does not exist' in capsys.readouterr().err

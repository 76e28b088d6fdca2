"""The interface table is the one definition: the topic table of docs/guide.md is generated from it, the
recorder's per-period topics and the analysis's types are its entries (the running graph is checked
against it in tests/dds/test_nodes_lockstep.py)."""
import re

from dr_ugv_analysis import TYPES
from dr_ugv_ros.interfaces import BY_NAME, TOPICS, markdown_table, publishers

from conftest import ROOT


def test_the_guides_topic_table_is_the_interface_table():
    readme = (ROOT / 'docs' / 'guide.md').read_text()
    block = re.search(r'<!-- topics:[^\n]*-->\n(.*?)\n<!-- end of topics -->', readme, re.S)
    assert block, 'docs/guide.md: the generated topic table is missing'
    assert block.group(1) == markdown_table()


def test_every_topic_once_with_a_known_profile_and_type_name():
    assert len(BY_NAME) == len(TOPICS)
    for t in TOPICS:
        assert t.qos in ('stream', 'latest') and re.fullmatch(r'\w+/msg/\w+', t.type), t
        assert t.name.startswith('/') and (t.per_period is False or t.qos == 'stream'), t


def test_publishers_of_every_node_topics_and_the_runners():
    nodes = {'diff_drive_sim', 'sensor_gate', 'pure_pursuit'}
    assert publishers('/diagnostics', nodes) == nodes
    assert publishers('/odom', nodes) == {'diff_drive_sim'}
    assert publishers('/run_outcome', nodes) == set()


def test_the_analysis_decodes_the_tables_types():
    assert all(TYPES[name] == BY_NAME[name].type for name in TYPES)

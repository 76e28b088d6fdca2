"""Bags as input, second round (issue 24): a damaged summary, metadata fields of the wrong type or range, a
file list naming files outside the bag, damaged QoS strings; salvage that fails leaves nothing behind.
Each ends in one line naming the file, or in a bag refused with the defect named; never a traceback or a
bag "verified complete" that is not (property-based where the input space is wide)."""
import importlib
import os
import shutil
import struct
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from runbags import write_run
from test_bag import L_PATH

from dr_ugv_analysis import analyze
from dr_ugv_bag import (
    BagError,
    CorruptBagError,
    IncompleteBagError,
    NotABagError,
    open_bag,
    read_raw,
    salvage,
)
from dr_ugv_bag.records import FOOTER_LEN

BOUND = settings(max_examples=12, deadline=10000, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope='module')
def good(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp('good') / 'run'
    write_run(bag, L_PATH, duration_s=6.0, goal_at_s=5.0)
    assert analyze(bag).report.complete
    return bag


def copy(good: Path, folder: Path) -> Path:
    bag = folder / 'bag'
    if bag.exists():
        shutil.rmtree(bag)
    shutil.copytree(good, bag)
    return bag


def edit_metadata(bag: Path, change) -> None:
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    change(meta['rosbag2_bagfile_information'])
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))


def test_a_damaged_summary_is_refused_by_its_crc(good, tmp_path):
    bag = copy(good, tmp_path)
    mcap, = bag.glob('*.mcap')
    data = bytearray(mcap.read_bytes())
    summary_start = struct.unpack_from('<Q', data, len(data) - FOOTER_LEN + 9)[0]
    assert summary_start                      # the writer leaves a summary, with its CRC in the footer
    data[summary_start + 20] ^= 0xFF
    mcap.write_bytes(bytes(data))
    with pytest.raises(CorruptBagError, match='summary CRC mismatch') as err:
        read_raw(open_bag(bag), ['/odom'])
    assert str(mcap) in str(err.value) and '\n' not in str(err.value)


@BOUND
@given(value=st.one_of(st.integers(-10**30, 0), st.integers(3600 * 10**9 + 1, 10**400),
                       st.text(min_size=1, max_size=20).filter(lambda t: not t.isdigit()),
                       st.sampled_from(['1e8', '0x10', ' 100000000', '100000000.0', '-100000000'])))
def test_a_run_record_of_the_wrong_type_or_range_refuses_the_bag_naming_the_field(good, tmp_path_factory,
                                                                                  value):
    bag = copy(good, tmp_path_factory.mktemp('period'))
    edit_metadata(bag, lambda info: info['custom_data'].__setitem__('period_ns', str(value)))
    with pytest.raises(IncompleteBagError, match='custom data period_ns: .* is not a whole number of ns'):
        analyze(bag)


@pytest.mark.parametrize('rel', ['../other/run_0.mcap', '/etc/passwd', 'sub/run_0.mcap', '..', None, 7])
def test_a_file_list_naming_anything_but_a_file_of_the_bag_folder_is_refused(good, tmp_path, rel):
    other = tmp_path / 'other'
    other.mkdir()
    shutil.copy(next(good.glob('*.mcap')), other / 'run_0.mcap')     # a valid MCAP, of another bag
    bag = copy(good, tmp_path)
    edit_metadata(bag, lambda info: info.__setitem__('relative_file_paths', [rel]))
    with pytest.raises(NotABagError, match='relative_file_paths names .*: not a file of the bag folder'):
        open_bag(bag)


@BOUND
@given(qos=st.one_of(st.text(max_size=30),
                     st.sampled_from(['- {depth: x}', ': : :', '[1, 2]', '- history: 3'])))
def test_a_damaged_qos_string_is_one_line_in_the_metadata_and_none_in_a_salvage(good, tmp_path_factory, qos):
    folder = tmp_path_factory.mktemp('qos')
    bag = copy(good, folder)
    edit_metadata(bag, lambda info: info['topics_with_message_count'][0]['topic_metadata'].__setitem__(
        'offered_qos_profiles', qos))
    try:
        opened = open_bag(bag)
    except NotABagError as err:
        assert '\n' not in str(err) and 'metadata.yaml' in str(err)
    else:
        assert opened.topics                  # a string rosbags reads as a QoS list: taken
    (bag / 'metadata.yaml').unlink()          # a salvage reads the QoS from the .mcap's own records
    out = salvage(bag, folder / 'salvaged')
    assert out.messages_saved > 0


def test_a_salvage_that_fails_leaves_no_half_written_bag(good, tmp_path, monkeypatch):
    salvage_module = importlib.import_module('dr_ugv_bag.salvage')
    bag = copy(good, tmp_path)

    def fail(*args):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(salvage_module.BagWriter, 'write', fail)
    with pytest.raises(OSError):
        salvage(bag, tmp_path / 'out')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag']      # no out, no staging folder
    assert sorted(os.listdir(bag)) == sorted(os.listdir(good))        # the input untouched


def test_every_bag_error_is_one_line_naming_a_file(good, tmp_path):
    bag = copy(good, tmp_path)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    with pytest.raises(BagError) as err:
        open_bag(bag)
    assert str(bag / 'metadata.yaml') in str(err.value) and '\n' not in str(err.value)

"""Bag verification before analysis: complete bags pass; lost, aborted, unproven or damaged ones are refused
with one line; salvage keeps every intact chunk and names the lost periods. Synthetic bags (runbags)."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from runbags import write_run

from dr_ugv_analysis import analyze
from dr_ugv_bag import CorruptBagError, IncompleteBagError, open_bag, read_raw, salvage
from dr_ugv_bag.verify import needed_topics, period_ranges, verify
from dr_ugv_experiments.cli import main

PATH = np.array([[0.0, 0.0], [10.0, 0.0]])


def run(tmp_path: Path, name: str = 'b', **kw) -> Path:
    bag = tmp_path / name
    write_run(bag, PATH, duration_s=kw.pop('duration_s', 30.0), N=3, **kw)
    return bag


def defects(bag: Path) -> tuple[str, ...]:
    b = open_bag(bag)
    return verify(b, read_raw(b, needed_topics(b))).defects


def test_a_complete_bag_has_no_defect_and_is_analysed(tmp_path):
    bag = run(tmp_path)
    assert defects(bag) == ()
    report = analyze(bag).report
    assert report.complete and report.defects == [] and report.outcome == 'duration_limit'


def test_lost_periods_are_named_and_the_bag_is_refused(tmp_path):
    bag = run(tmp_path, lose=lambda topic, k: topic == '/odom' and 50 <= k <= 60)
    found = defects(bag)
    assert '/odom: 11 of periods 10000–10300 missing (10050–10060)' in found     # t0 = 1000 s, T = 0.1 s
    assert '/odom: 301 messages published, 290 recorded' in found
    with pytest.raises(IncompleteBagError, match=r'incomplete: .*/odom: 11 of periods'):
        analyze(bag)
    report = analyze(bag, allow_incomplete=True).report
    assert not report.complete and '/odom: 301 messages published, 290 recorded' in report.defects


def test_a_lost_sample_breaks_the_schedule_check(tmp_path):
    bag = run(tmp_path, lose=lambda topic, k: topic == '/sensor/pose' and k == 30)
    assert any(d.startswith('/sensor/pose: 100 messages where 101 are due; lacking periods 10030')
               for d in defects(bag))


def test_an_aborted_run_and_a_bag_without_integrity_record_are_incomplete(tmp_path):
    assert 'run aborted: synthetic fault' in defects(run(tmp_path, 'a', outcome='aborted'))
    old = run(tmp_path, 'o', custom_data={'period_ns': ''}, skip=('/publish_counts', '/run_outcome'))
    assert any(d.startswith('no run-integrity record') for d in defects(old))


def test_metadata_counts_must_match_the_file(tmp_path):
    bag = run(tmp_path)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    entry = next(t for t in meta['rosbag2_bagfile_information']['topics_with_message_count']
                 if t['topic_metadata']['name'] == '/odom')
    entry['message_count'] += 1
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    assert '/odom: metadata.yaml counts 302 messages, the file holds 301' in defects(bag)


def test_figures_come_from_stamps_not_receive_times(tmp_path):
    """The same messages received 0.001 s or 25 s late (a recorder lagging behind) give the same figures;
    the sensor energy is the gate's cumulative count at the goal stamp: samples by then x energy each."""
    quick = analyze(run(tmp_path, 'q', goal_at_s=20.0, energy_per_sample=0.01)).report
    late = analyze(run(tmp_path, 'l', goal_at_s=20.0, energy_per_sample=0.01,
                       recv_delay_ns=25_000_000_000)).report
    assert {k: v for k, v in vars(quick).items() if k != 'bag'} == \
        {k: v for k, v in vars(late).items() if k != 'bag'}
    assert quick.completion_time_s == pytest.approx(20.1)          # the first sample at or after 20 s
    assert quick.sensor_energy_J == pytest.approx(0.01 * (201 // 3 + 1))


def test_report_refuses_with_one_line_or_marks_with_allow_incomplete(tmp_path, capsys):
    bag = run(tmp_path, lose=lambda topic, k: topic == '/clock' and k == 7)
    assert main(['bag', 'report', str(bag)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bag) in err
    assert '/clock: 1 of periods 10000–10300 missing (10007)' in err
    assert main(['bag', 'report', str(bag), '--allow-incomplete', '--json']) == 0
    out = json.loads(capsys.readouterr().out)['runs'][0]
    assert out['complete'] is False and '/clock: 1 of periods 10000–10300 missing (10007)' in out['defects']


def chunks(mcap: Path) -> list:
    with mcap.open('rb') as fh:
        return sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def damage(bag: Path, offset_of) -> tuple[Path, object]:
    """Flip one byte of the middle chunk at ``offset_of(chunk index)``; the damaged copy and that chunk."""
    out = bag.with_name(bag.name + '_damaged')
    shutil.copytree(bag, out)
    mcap = out / f'{bag.name}_0.mcap'
    chunk = chunks(mcap)[len(chunks(mcap)) // 2]
    data = bytearray(mcap.read_bytes())
    data[offset_of(chunk)] ^= 0x5A
    mcap.write_bytes(bytes(data))
    return out, chunk


# Byte offsets in a Chunk record: opcode 1, length 8, message start/end time 16, size 8, CRC 4, compression
# string (4 + 0), records length 8, records. A payload byte is inside the records.
DAMAGE = {'payload': lambda c: c.chunk_start_offset + 9 + 40 + c.compressed_size // 2,
          'chunk header, records length': lambda c: c.chunk_start_offset + 9 + 32 + 5,
          'CRC': lambda c: c.chunk_start_offset + 9 + 25}


def test_a_damaged_chunk_time_is_refused_but_loses_no_message(tmp_path):
    """The chunk's start time is outside its CRC: the chunk index in the summary catches it; the records
    themselves are intact, so salvage keeps them all."""
    bag = run(tmp_path)
    damaged, _ = damage(bag, lambda c: c.chunk_start_offset + 9 + 3)
    with pytest.raises(CorruptBagError, match='does not match its entry in the chunk index'):
        analyze(damaged)
    result = salvage(damaged, tmp_path / 'saved')
    assert result.messages_saved == open_bag(bag).message_count and result.damaged == ()


@pytest.mark.parametrize('where', DAMAGE)
def test_damage_is_refused_and_salvage_keeps_every_other_chunk(tmp_path, where):
    bag = run(tmp_path, duration_s=120.0)
    damaged, chunk = damage(bag, DAMAGE[where])
    with pytest.raises(CorruptBagError, match=f'(chunk|record) at byte {chunk.chunk_start_offset}'):
        analyze(damaged)
    result = salvage(damaged, tmp_path / 'saved')
    # An independent account of what the damaged chunk held: mcap's stream reader over the intact original.
    with (bag / f'{bag.name}_0.mcap').open('rb') as fh:
        records = list(StreamReader(fh, emit_chunks=True, validate_crcs=True).records)
    held = {r.message_start_time: sum(isinstance(m, Message) for m in breakup_chunk(r))
            for r in records if isinstance(r, Chunk)}
    inside, in_chunk = sum(held.values()), held[chunk.message_start_time]
    assert result.messages_saved == inside - in_chunk
    assert result.damaged[0][0] == chunk.chunk_start_offset and len(result.damaged) == 1
    lost = np.array(result.lost_periods)
    assert len(lost) and period_ranges(lost).count('–') <= 1            # one run of periods
    assert (lost * 100_000_000 >= chunk.message_start_time - 100_000_001).all()
    assert (lost * 100_000_000 <= chunk.message_end_time).all()


def test_salvage_of_a_healthy_bag_loses_nothing(tmp_path):
    bag = run(tmp_path)
    result = salvage(bag, tmp_path / 'copy')
    assert result.bytes_lost == 0 and result.damaged == () and result.lost_periods == ()
    assert result.messages_saved == open_bag(bag).message_count


def test_period_ranges():
    assert period_ranges(np.array([1, 2, 3, 7, 9, 10])) == '1–3, 7, 9–10'
    assert period_ranges(np.array([1, 3, 5, 7]), most=2) == '1, 3 (+2 more ranges)'

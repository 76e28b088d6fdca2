"""Hostile YAML through every reader of input files (issue 24, the YAML class): duplicate keys, aliases
(the anchor bomb), deep nesting, too many nodes, FIFOs and devices, files over the limit. Each reader ends
in its own one-line error naming the file and saying why, never another exception, a hang or a document
taken silently (property-based, hypothesis; the references: PyYAML's own safe_load of the same text, and
the byte count of the file)."""
import os
import tempfile
import threading
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dr_ugv_bag import BagError, open_bag
from dr_ugv_base.yamlio import MAX_DEPTH, MAX_FILE_BYTES, MAX_NODES, load
from dr_ugv_control.controllers import ControllersFileError, load_controllers
from dr_ugv_control.loopfile import LoopFileError, load_loop
from dr_ugv_experiments.scenario import ScenarioError, load_scenario
from dr_ugv_experiments.study.spec import StudyError, load_study
from dr_ugv_pursuit.path import PathFileError, load_path

BOUND = settings(max_examples=40, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture])


class BagReader:
    """open_bag reads <folder>/metadata.yaml: the file given is put there (a copy; a link to anything
    else), in a folder of its own."""

    def __call__(self, path: Path):
        self.folder = Path(tempfile.mkdtemp(prefix='hostile-bag-')) / 'bag'
        self.folder.mkdir()
        target = self.folder / 'metadata.yaml'
        if path.is_file():
            target.write_bytes(path.read_bytes())
        else:
            target.symlink_to(path)
        return open_bag(self.folder)

    def named(self, path: Path) -> Path:
        return self.folder / 'metadata.yaml'


READERS = {'loop file': (load_loop, LoopFileError),
           'controllers file': (load_controllers, ControllersFileError),
           'scenario': (load_scenario, ScenarioError), 'study': (load_study, StudyError),
           'path file': (load_path, PathFileError), 'bag metadata': (BagReader(), BagError)}

keys = st.sampled_from(['T', 'N', 'name', 'path', 'a', 'b'])
scalars = st.one_of(st.integers(-5, 5), st.floats(allow_nan=False, allow_infinity=False), st.just('x'))


def with_duplicate(key: str, first, second) -> str:
    return f'{key}: {first!r}\nother: 1\n{key}: {second!r}\n'


def with_alias(key: str) -> str:
    return f'base: &a [1, 2, 3]\n{key}: *a\n'


def nested(depth: int) -> str:
    return 'a: ' + '[' * depth + '1' + ']' * depth + '\n'


hostile = st.one_of(
    st.builds(with_duplicate, keys, scalars, scalars).map(lambda t: ('duplicate key', t)),
    st.builds(with_alias, keys).map(lambda t: ('an alias', t)),
    st.integers(MAX_DEPTH + 1, 5000).map(lambda d: ('nested deeper than', nested(d))),
)


def one_line(err: Exception, path, reader: str) -> str:
    """The error's text: one line naming the file (for a bag, its metadata.yaml)."""
    read = READERS[reader][0]
    named = read.named(Path(path)) if hasattr(read, 'named') else path
    text = str(err)
    assert '\n' not in text and str(named) in text, text
    return text


@BOUND
@given(case=hostile, reader=st.sampled_from(sorted(READERS)))
def test_a_hostile_document_is_refused_by_every_reader_with_its_reason_and_line(tmp_path_factory, case,
                                                                                   reader):
    why, text = case
    path = tmp_path_factory.mktemp('hostile') / 'input.yaml'
    path.write_text(text)
    read, error = READERS[reader]
    with pytest.raises(error) as caught:
        read(path)
    message = one_line(caught.value, path, reader)
    assert why in message and '(line ' in message
    if why == 'duplicate key':         # PyYAML itself takes the last value silently: the refusal is ours
        assert isinstance(yaml.safe_load(text), dict)


def test_the_anchor_bomb_is_refused_at_once():
    bomb = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + ''.join(
        f'{c}: &{c} [{",".join(["*" + p] * 9)}]\n' for p, c in zip('abcdefgh', 'bcdefghi', strict=True))
    with pytest.raises(yaml.YAMLError, match='an alias'):
        load(bomb)


def test_a_document_of_more_nodes_than_the_limit_is_refused():
    with pytest.raises(yaml.YAMLError, match=f'more than {MAX_NODES} nodes'):
        load('[' + ','.join(['1'] * (MAX_NODES + 1)) + ']')
    assert len(load('[' + ','.join(['1'] * 1000) + ']')) == 1000       # a long path file is fine


@pytest.mark.parametrize('reader', sorted(READERS))
def test_a_fifo_a_device_and_a_file_over_the_limit_end_in_one_line(tmp_path, reader):
    read, error = READERS[reader]
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    big = tmp_path / 'big.yaml'
    big.write_bytes(b'a: [' + b'1,' * (MAX_FILE_BYTES // 2) + b'1]\n')
    assert big.stat().st_size > MAX_FILE_BYTES
    for path, why in ((fifo, 'not a regular file'), ('/dev/zero', 'not a regular file'),
                      (big, f'larger than the {MAX_FILE_BYTES} bytes accepted')):
        outcome = []

        def attempt(path=path, outcome=outcome):
            try:
                read(Path(path))
            except error as exc:
                outcome.append(exc)
        worker = threading.Thread(target=attempt, daemon=True)
        worker.start()
        worker.join(10)
        assert not worker.is_alive(), f'{reader} hangs on {path}'
        assert outcome and why in one_line(outcome[0], path, reader), outcome

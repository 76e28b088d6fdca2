"""The one reader of YAML input (loop, controllers, scenario, study and path files, the scenario stored in
a bag, bag metadata), safe against hostile files: regular files only, a byte limit enforced on read, a
nesting depth and a node count limit, no aliases (no anchor bomb), a duplicate key refused with its name and
line. Numbers are YAML 1.2's: ``1e-3`` is a float, as in YAML 1.2, JSON and every language but PyYAML
(which follows YAML 1.1 and reads it as a string)."""
from __future__ import annotations

import os
import re
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from yaml.events import AliasEvent, CollectionStartEvent

__all__ = ['Loader', 'load', 'why_not', 'read_file', 'read_named', 'write_output', 'RefusedDocument',
           'MAX_FILE_BYTES', 'MAX_DEPTH', 'MAX_NODES']

# An input file larger than this is refused: it is read up to one byte more, never further.
MAX_FILE_BYTES = 2 * 2**20
# Deeper nesting, or more nodes, than any input of the project has (a path of 10^4 points: ~3·10^4 nodes).
MAX_DEPTH = 32
MAX_NODES = 200_000


class RefusedDocument(yaml.YAMLError):
    """A document the reader refuses (alias, duplicate key, too deep, too many nodes), with its line."""

    def __init__(self, problem: str, mark=None):
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


class Loader(yaml.SafeLoader):
    """yaml.SafeLoader whose floats are YAML 1.2's, refusing aliases, duplicate keys, nesting deeper than
    :data:`MAX_DEPTH` and documents of more than :data:`MAX_NODES` nodes."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = self._nodes = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, AliasEvent):
            raise RefusedDocument(f'an alias (*{event.anchor}): anchors and aliases are not accepted',
                             event.start_mark)
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise RefusedDocument(f'more than {MAX_NODES} nodes', event.start_mark)
        nested = isinstance(event, CollectionStartEvent)
        self._depth += nested
        if self._depth > MAX_DEPTH:
            raise RefusedDocument(f'nested deeper than {MAX_DEPTH} levels', event.start_mark)
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= nested

    def construct_yaml_int(self, node):
        try:
            return super().construct_yaml_int(node)
        except ValueError:           # more digits than Python converts (4300): no input has such a number
            raise RefusedDocument(f'an integer of {len(node.value)} digits', node.start_mark) from None

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:           # an unhashable key: the base class says so
                break
            if duplicate:
                raise RefusedDocument(f'duplicate key {key!r} (first at line {seen[key] + 1})',
                                 key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep)


# YAML 1.2 core schema float, plus the 1.1 forms PyYAML already takes (1_000.5, .inf, .nan)
_FLOAT = re.compile(r'''^(?:[-+]?(?:\.[0-9_]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$''', re.X)
Loader.yaml_implicit_resolvers = {k: [(tag, rx) for tag, rx in v if tag != 'tag:yaml.org,2002:float']
                                  for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver('tag:yaml.org,2002:float', _FLOAT, list('-+0123456789.'))
Loader.add_constructor('tag:yaml.org,2002:int', Loader.construct_yaml_int)


def load(text: str) -> Any:
    """The document in ``text`` (yaml.YAMLError; :class:`RefusedDocument` for what the reader refuses)."""
    return yaml.load(text, Loader=Loader)


def why_not(exc: yaml.YAMLError) -> str:
    """One line for a document that does not load: what and where."""
    mark = getattr(exc, 'problem_mark', None)
    where = f' (line {mark.line + 1})' if mark else ''
    if isinstance(exc, RefusedDocument):
        return f'{exc.problem}{where}'
    return f'not valid YAML{where}'


def read_file(path: str | Path, error: Callable[[Path, str, str], Exception], what: str) -> Any:
    """The YAML document of the file ``path``, or ``error(path, '', message)`` raised saying why it cannot
    be read: missing or unreadable, not a regular file (a FIFO, a device), too large, not text (UTF-8), not
    valid YAML or refused by the :class:`Loader` (with its line)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)     # a FIFO must not block the open
        with os.fdopen(fd, 'rb') as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise error(path, '', f'not a {what}: not a regular file')
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise error(path, '', f'cannot read {what}: {exc.strerror or exc}') from None
    if len(data) > MAX_FILE_BYTES:
        raise error(path, '', f'{what} larger than the {MAX_FILE_BYTES} bytes accepted')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError:
        raise error(path, '', f'not a {what}: not UTF-8 text') from None
    try:
        return load(text)
    except yaml.YAMLError as exc:
        raise error(path, '', why_not(exc)) from None


def write_output(path: str | Path, text: str) -> None:
    """Write an output file whole or not at all: into a temporary file beside it, then renamed over it (a
    device or FIFO, say /dev/stdout, is written directly). An OSError names the file."""
    path = Path(path)
    try:
        if path.exists() and not path.is_file():
            path.write_text(text, encoding='utf-8')
            return
        tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
        try:
            tmp.write_text(text, encoding='utf-8')
            tmp.replace(path)
        finally:
            tmp.unlink(missing_ok=True)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None


def read_named(name: str | Path, error: Callable[[object, str, str], Exception],
               what: str) -> tuple[Any, Path]:
    """(the document, its path) of the input file ``name``: a path from the working directory, or
    ``package://<pkg>/<file>`` (an installed one); ``error`` as for :func:`read_file`."""
    from dr_ugv_base.share import resolve
    try:
        path = resolve(name, Path.cwd())
    except ValueError as exc:
        raise error(name, '', str(exc)) from None
    return read_file(path, error, what), path

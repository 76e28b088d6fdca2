"""YAML input files read safely, with YAML 1.2 numbers: ``1e-3`` is a float, as in YAML 1.2, JSON and
every language but PyYAML (which follows YAML 1.1 and reads it as a string)."""
from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

__all__ = ['Loader', 'load', 'read_file', 'read_named', 'MAX_FILE_BYTES']

# An input file (loop, scenario, path, controllers) larger than this is refused unread.
MAX_FILE_BYTES = 10 * 2**20


class Loader(yaml.SafeLoader):
    """yaml.SafeLoader whose floats are YAML 1.2's (no tags beyond the safe ones)."""


# YAML 1.2 core schema float, plus the 1.1 forms PyYAML already takes (1_000.5, .inf, .nan)
_FLOAT = re.compile(r'''^(?:[-+]?(?:\.[0-9_]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$''', re.X)
Loader.yaml_implicit_resolvers = {k: [(tag, rx) for tag, rx in v if tag != 'tag:yaml.org,2002:float']
                                  for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver('tag:yaml.org,2002:float', _FLOAT, list('-+0123456789.'))


def load(text: str) -> Any:
    """The document in ``text`` (raises yaml.YAMLError)."""
    return yaml.load(text, Loader=Loader)


def read_file(path: str | Path, error: Callable[[Path, str, str], Exception], what: str) -> Any:
    """The YAML document of the file ``path``, or ``error(path, '', message)`` raised saying why it cannot
    be read: missing or unreadable, too large, not text (UTF-8), not valid YAML (with its line)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise error(path, '', f'{what} of {size} bytes: larger than the {MAX_FILE_BYTES} accepted')
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise error(path, '', f'cannot read {what}: {exc.strerror or exc}') from None
    except UnicodeDecodeError:
        raise error(path, '', f'not a {what}: not UTF-8 text') from None
    try:
        return load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        raise error(path, '', f'not valid YAML{f" (line {mark.line + 1})" if mark else ""}') from None


def read_named(name: str | Path, error: Callable[[object, str, str], Exception],
               what: str) -> tuple[Any, Path]:
    """(the document, its path) of the input file ``name``: a path from the working directory, or
    ``package://<pkg>/<file>`` (an installed one); ``error`` as for :func:`read_file`."""
    from .share import resolve
    try:
        path = resolve(name, Path.cwd())
    except ValueError as exc:
        raise error(name, '', str(exc)) from None
    return read_file(path, error, what), path

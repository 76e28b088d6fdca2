"""The errors of reading a bag: each ``str()`` is one line, ``<path>: <reason>``, with both as fields."""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ['BagError', 'BagMissingError', 'NotABagError', 'CorruptBagError', 'MissingTopicError',
           'IncompleteBagError']


class BagError(Exception):
    """A bag that cannot be used; ``str()`` is one line: ``<path>: <reason>``."""

    def __init__(self, path: str | os.PathLike[str], reason: str) -> None:
        self.path = Path(path)
        self.reason = ' '.join(str(reason).split())
        super().__init__(f'{self.path}: {self.reason}')

    def __reduce__(self):  # pickled as it was made (a Dask worker's analysis sends it back)
        return type(self), (self.path, self.reason)


class BagMissingError(BagError):
    """The path does not exist."""


class NotABagError(BagError):
    """The path exists but is not a rosbag2 bag on MCAP (no or bad metadata.yaml, wrong storage)."""


class CorruptBagError(BagError):
    """The bag is truncated (writer killed: no MCAP footer) or its MCAP data is corrupt."""


class MissingTopicError(BagError):
    """The bag lacks a topic the analysis needs."""


class IncompleteBagError(BagError):
    """The bag does not prove that it holds the whole run (dr_ugv_bag.verify lists why)."""

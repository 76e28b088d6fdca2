"""The few operations by which a control rule is written once for one loop and for a bank of loops.

One loop's signals are numbers and its conditions bools; a bank's (the batched runner's runs) are arrays
over its loops, with NaN for a sample that is not there. :func:`select`, :func:`negate` and :func:`some`
take either, so that the strategies and the loop supervisor are the same lines in a node, in the offline
run and in the batched one. On numbers they stay plain Python (a node's period pays no numpy call).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['select', 'negate', 'some', 'measured', 'positions']


def select(cond, a, b):
    """``a`` where ``cond``, else ``b``."""
    if isinstance(cond, (bool, np.bool_)):
        return a if cond else b
    return np.where(cond, a, b)


def negate(cond):
    """Not ``cond``."""
    return not cond if isinstance(cond, (bool, np.bool_)) else np.logical_not(cond)


def some(cond) -> bool:
    """Whether ``cond`` holds anywhere (for one loop: whether it holds)."""
    return bool(cond) if isinstance(cond, (bool, np.bool_)) else bool(cond.any())


def measured(y):
    """Whether sample ``y`` exists: not None (one loop) and not NaN (a bank, or a bad number)."""
    if y is None:
        return False
    return not math.isnan(y) if isinstance(y, float) else np.logical_not(np.isnan(y))


def positions(at: np.ndarray):
    """The loops ``at`` (sorted indices into a bank) as an index: a slice where they are in a row (numpy
    then gives views, not copies), else the indices."""
    return slice(int(at[0]), int(at[-1]) + 1) if len(at) and at[-1] - at[0] + 1 == len(at) else at

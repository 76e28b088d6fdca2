"""The per-wheel control strategies, one :meth:`update` per fast period T.

Each strategy receives the reference r(k) and the measured output y(k), or ``None`` when the
sample k was not measured, and returns the command u(k). They do not know the sensor schedule:
the measurement pattern (``patterns``) decides which samples exist, and each strategy says below
what it does with a missing one.

* ``fast`` (Fig. 1): e = r - y, u = G_R^T e. A missing sample is replaced by the last measured one
  (0 before the first): what a plain single-rate loop does with sample losses.
* ``ic`` (Fig. 2, eq. 1): the real output when a sample exists (k mod N = 0 in the paper), else
  the output of the model G_model^T, which runs in parallel driven by the same u and is never
  reset.
* ``ic-realign``: as ``ic``, but the model output is re-aligned with every real sample by an
  offset (y - y_model at that sample) held until the next one; the model state is untouched.
* ``mbdr`` (Fig. 3): on the slow grid (k mod N = 0) e = r - y and v = G1^{NT} e; v is held for N
  periods (H^{NT,T}); u(k) = G2^T v every period. If the sample due on the slow grid is missing,
  v stays held and G1 is not stepped; samples off the slow grid are not used (counted in
  ``ignored``).

One strategy object runs one loop (numbers; a node, the offline run) or a bank of loops of one strategy
(arrays over runs, each with its own controllers: the batched runner), by the same lines: a missing sample
is then NaN, and ``where`` says which loops of the bank are stepped (:mod:`.masks`).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dr_ugv_control.blocks import block
from dr_ugv_control.controllers import Controllers
from dr_ugv_control.masks import measured, negate, positions, select, some
from dr_ugv_control.names import STRATEGIES
from dr_ugv_control.patterns import on_slow_grid

__all__ = ['Strategy', 'FastPI', 'Inferential', 'MBDR', 'MixedBank', 'STRATEGIES', 'make_strategy',
           'make_bank']


class Strategy:
    """Common interface: ``update(r, y, where=True) -> u`` once per fast period, ``reset(where=True)``
    (``where``: the loops of a bank it applies to; the others keep their state).

    ``signals`` holds the internal signals of the last update (for logging and ROS topics).
    """

    name = 'strategy'

    def __init__(self):
        self.signals: dict = {}
        self.missing = 0   # samples the strategy needed but did not get

    def update(self, r, y, where=True):
        raise NotImplementedError

    def reset(self, where=True) -> None:
        self.signals = {}
        self.missing = select(where, 0, self.missing)


class FastPI(Strategy):
    """Single-rate loop u = G_R^T (r - y) (Fig. 1)."""

    name = 'fast'

    def __init__(self, GR):
        super().__init__()
        self.controller = block(GR)
        self.y_held = 0.0

    def update(self, r, y, where=True):
        has = measured(y)
        self.missing += where & negate(has)
        self.y_held = select(where & has, y, self.y_held)
        e = r - self.y_held
        u = self.controller.step(e, where)
        self.signals = {'output_used': self.y_held, 'error': e}
        return u

    def reset(self, where=True) -> None:
        super().reset(where)
        self.controller.reset(where)
        self.y_held = select(where, 0.0, self.y_held)


class Inferential(Strategy):
    """Dual-rate inferential control (Fig. 2): a model fills the samples that are not measured."""

    name = 'ic'

    def __init__(self, GR, model_T, realign: bool = False):
        super().__init__()
        self.controller = block(GR)
        self.model = block(model_T)
        if not self.model.strictly_proper:
            raise ValueError('the IC model must be strictly proper')
        self.realign = realign
        self.offset = 0.0
        if realign:
            self.name = 'ic-realign'

    def update(self, r, y, where=True):
        has = measured(y)
        y_model = self.model.free_output()
        self.missing += where & negate(has)
        y_used = select(has, y, y_model + self.offset)
        if self.realign:
            self.offset = select(where & has, y_used - y_model, self.offset)
        e = r - y_used
        u = self.controller.step(e, where)
        self.model.step(u, where)
        self.signals = {'output_used': y_used, 'model_output': y_model, 'error': e}
        return u

    def reset(self, where=True) -> None:
        super().reset(where)
        self.controller.reset(where)
        self.model.reset(where)
        self.offset = select(where, 0.0, self.offset)


class MBDR(Strategy):
    """Model-based dual-rate control (Fig. 3): G1 at N*T, hold H^{NT,T}, G2 at T."""

    name = 'mbdr'

    def __init__(self, G1, G2, N):
        super().__init__()
        self.slow = block(G1)
        self.fast = block(G2)
        self.N = N
        self.k = 0          # periods since the reset: the slow grid is the strategy's own
        self.v = 0.0
        self.ignored = 0

    def update(self, r, y, where=True):
        has = measured(y)
        slow = where & on_slow_grid(self.k, self.N)
        self.missing += slow & negate(has)
        self.ignored += where & negate(slow) & has
        step = slow & has
        if some(step):          # G1 only on the slow grid (off it, N - 1 of N periods, nothing to compute)
            self.v = select(step, self.slow.step(r - select(has, y, 0.0), step), self.v)
        self.k += where
        u = self.fast.step(self.v, where)
        self.signals = {'slow_output': self.v}
        return u

    def reset(self, where=True) -> None:
        super().reset(where)
        self.slow.reset(where)
        self.fast.reset(where)
        self.k = select(where, 0, self.k)
        self.v = select(where, 0.0, self.v)
        self.ignored = select(where, 0, self.ignored)


class MixedBank(Strategy):
    """Loops of several strategies as one bank: each strategy's own bank steps its loops (``parts``: the
    indices of its loops among the ``size``, and its bank). ``where`` is an array here."""

    name = 'mixed'

    def __init__(self, parts: Sequence[tuple[np.ndarray, Strategy]], size: int):
        super().__init__()
        self.parts, self.size = parts, size

    def update(self, r, y, where):
        u = np.zeros(self.size)
        for idx, strategy in self.parts:
            u[idx] = strategy.update(r[idx], y[idx], where[idx])
        return u

    def reset(self, where) -> None:
        for idx, strategy in self.parts:
            strategy.reset(where[idx])


def make_bank(names: Sequence[str], controllers: Sequence[Controllers]) -> Strategy:
    """One loop per element: the strategy ``names[i]`` running ``controllers[i]``, the loops of each strategy
    as one bank of it."""
    names = np.asarray(names)
    parts = []
    for name in dict.fromkeys(names.tolist()):
        at = np.flatnonzero(names == name)
        parts.append((positions(at), make_strategy(name, [controllers[i] for i in at])))
    return MixedBank(parts, len(names))


def make_strategy(name: str, controllers: Controllers | Sequence[Controllers]) -> Strategy:
    """The strategy ``name`` (one of STRATEGIES) running ``controllers`` (``Design.controllers``), or a bank
    of it with one loop per element of a sequence of them."""
    bank = not isinstance(controllers, Controllers)

    def part(key: str):
        return [getattr(c, key) for c in controllers] if bank else getattr(controllers, key)
    if name == 'fast':
        return FastPI(part('GR'))
    if name in ('ic', 'ic-realign'):
        return Inferential(part('GR'), part('model_T'), realign=name == 'ic-realign')
    if name == 'mbdr':
        G1, G2, N = part('G1'), part('G2'), part('N')
        if any(tf is None for tf in (G1 + G2 if bank else [G1, G2])):
            raise ValueError('these controllers have no usable MBDR pair (see the design\'s mbdr_problem)')
        return MBDR(G1, G2, np.array(N) if bank else N)
    raise ValueError(f'unknown strategy {name!r} (expected one of {", ".join(STRATEGIES)})')

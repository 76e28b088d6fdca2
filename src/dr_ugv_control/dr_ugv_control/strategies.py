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
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .blocks import DiscreteBlocks
from .controllers import Controllers
from .names import STRATEGIES

__all__ = ['Strategy', 'Strategies', 'FastPI', 'Inferential', 'MBDR', 'STRATEGIES', 'make_strategy']


class Strategies:
    """The strategies of many loops, one per run (each ``kind`` of STRATEGIES with its ``Controllers``),
    updated together on arrays: the rules above written once, for the batched runner and, as a bank of
    one, for :class:`Strategy`. ``missing`` and ``ignored`` count per run (see the module doc)."""

    def __init__(self, kinds: Sequence[str], controllers: Sequence[Controllers]):
        kind = np.array(kinds)
        self.fast, self.mbdr = kind == 'fast', kind == 'mbdr'
        self.realign = kind == 'ic-realign'
        self.ic = (kind == 'ic') | self.realign
        if any(m and (c.G1 is None or c.G2 is None) for c, m in zip(controllers, self.mbdr, strict=True)):
            raise ValueError("a run's controllers have no usable MBDR pair (see the design's mbdr_problem)")
        pairs = list(zip(controllers, self.mbdr, self.ic, strict=True))
        self.GR = DiscreteBlocks([c.GR if not m else None for c, m, _ in pairs])
        self.model = DiscreteBlocks([c.model_T if i else None for c, _, i in pairs])
        if any(D.any() for _, _, _, D, _ in self.model.groups):
            raise ValueError('the IC model must be strictly proper')
        self.G1 = DiscreteBlocks([c.G1 if m else None for c, m, _ in pairs])
        self.G2 = DiscreteBlocks([c.G2 if m else None for c, m, _ in pairs])
        self.N = np.array([c.N for c in controllers])
        B = len(kinds)
        self.y_held, self.offset, self.v = np.zeros(B), np.zeros(B), np.zeros(B)
        self.k = np.zeros(B, dtype=np.int64)          # MBDR's own period count since its reset
        self.missing, self.ignored = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
        self.y_used = self.y_model = self.e = np.zeros(B)

    def update(self, r: np.ndarray, y: np.ndarray, has_y: np.ndarray, run: np.ndarray) -> np.ndarray:
        """u(k) of the runs ``run`` (0 elsewhere, their state kept) for references r and samples y (where
        ``has_y``)."""
        y0 = np.where(has_y, y, 0.0)
        slow_grid = self.k % self.N == 0
        self.missing += run & ~has_y & ~(self.mbdr & ~slow_grid)
        self.ignored += run & has_y & self.mbdr & ~slow_grid
        # fast: the last measured sample; ic: the model's output where none (ic-realign: shifted)
        self.y_held = np.where(run & self.fast & has_y, y0, self.y_held)
        self.y_model = self.model.free_output()
        self.y_used = np.where(self.fast, self.y_held, np.where(has_y, y0, self.y_model + self.offset))
        self.offset = np.where(run & self.realign & has_y, y0 - self.y_model, self.offset)
        self.e = r - self.y_used
        u_pi = self.GR.step(self.e, run & ~self.mbdr)
        self.model.step(u_pi, run & self.ic)
        # mbdr: G1 on the slow grid when the sample is there, v held, G2 every period
        slow = run & self.mbdr & slow_grid & has_y
        self.v = np.where(slow, self.G1.step(r - y0, slow), self.v)
        self.k += run & self.mbdr
        u_mb = self.G2.step(self.v, run & self.mbdr)
        return np.where(run, np.where(self.mbdr, u_mb, u_pi), 0.0)

    def reset(self, mask: np.ndarray) -> None:
        for block in (self.GR, self.model, self.G1, self.G2):
            block.reset(mask)
        for a in (self.y_held, self.offset, self.v):
            a[mask] = 0.0
        self.k[mask] = 0


class Strategy:
    """One loop: ``update(r, y) -> u`` once per fast period (y None: no sample), ``reset()``; a
    :class:`Strategies` of one. ``signals`` holds the internal signals of the last update (for logging
    and ROS topics); ``missing`` the samples it needed but did not get."""

    name = 'strategy'
    SIGNALS: tuple[str, ...] = ()
    ONE = np.ones(1, bool)

    def __init__(self, controllers: Controllers):
        self.bank = Strategies([self.name], [controllers])
        self.signals: dict[str, float] = {}

    @property
    def missing(self) -> int:
        return int(self.bank.missing[0])

    def update(self, r: float, y: float | None) -> float:
        u = self.bank.update(np.array([r], dtype=float), np.array([0.0 if y is None else y], dtype=float),
                             np.array([y is not None]), self.ONE)
        self.signals = {name: float(getattr(self.bank, name)[0]) for name in self.SIGNALS}
        return float(u[0])

    def reset(self) -> None:
        self.bank.reset(self.ONE)
        self.bank.missing[:] = 0
        self.bank.ignored[:] = 0
        self.signals = {}


class FastPI(Strategy):
    """Single-rate loop u = G_R^T (r - y) (Fig. 1)."""

    name = 'fast'
    SIGNALS = ('y_used', 'e')


class Inferential(Strategy):
    """Dual-rate inferential control (Fig. 2): a model fills the samples that are not measured."""

    name = 'ic'
    SIGNALS = ('y_used', 'y_model', 'e')

    def __init__(self, controllers: Controllers, realign: bool = False):
        if realign:
            self.name = 'ic-realign'
        super().__init__(controllers)


class MBDR(Strategy):
    """Model-based dual-rate control (Fig. 3): G1 at N*T, hold H^{NT,T}, G2 at T."""

    name = 'mbdr'
    SIGNALS = ('v',)

    @property
    def v(self) -> float:
        return float(self.bank.v[0])

    @property
    def ignored(self) -> int:
        return int(self.bank.ignored[0])


def make_strategy(name: str, controllers: Controllers) -> Strategy:
    """The strategy ``name`` (one of STRATEGIES) running ``controllers`` (``Design.controllers``)."""
    c = controllers
    if name == 'fast':
        return FastPI(c)
    if name in ('ic', 'ic-realign'):
        return Inferential(c, realign=name == 'ic-realign')
    if name == 'mbdr':
        if c.G1 is None or c.G2 is None:
            raise ValueError('these controllers have no usable MBDR pair (see the design\'s mbdr_problem)')
        return MBDR(c)
    raise ValueError(f'unknown strategy {name!r} (expected one of {", ".join(STRATEGIES)})')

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

from dr_ugv_control.blocks import DiscreteBlock
from dr_ugv_control.controllers import Controllers
from dr_ugv_control.names import STRATEGIES
from dr_ugv_control.patterns import on_slow_grid

__all__ = ['Strategy', 'FastPI', 'Inferential', 'MBDR', 'STRATEGIES', 'make_strategy']


class Strategy:
    """Common interface: ``update(r, y) -> u`` once per fast period, ``reset()``.

    ``signals`` holds the internal signals of the last update (for logging and ROS topics).
    """

    name = 'strategy'

    def __init__(self):
        self.signals: dict[str, float] = {}
        self.missing = 0   # samples the strategy needed but did not get

    def update(self, r: float, y: float | None) -> float:
        raise NotImplementedError

    def reset(self) -> None:
        self.signals = {}
        self.missing = 0


class FastPI(Strategy):
    """Single-rate loop u = G_R^T (r - y) (Fig. 1)."""

    name = 'fast'

    def __init__(self, GR):
        super().__init__()
        self.controller = DiscreteBlock(GR)
        self.y_held = 0.0

    def update(self, r: float, y: float | None) -> float:
        if y is None:
            self.missing += 1
        else:
            self.y_held = y
        e = r - self.y_held
        u = self.controller.step(e)
        self.signals = {'y_used': self.y_held, 'e': e}
        return u

    def reset(self) -> None:
        super().reset()
        self.controller.reset()
        self.y_held = 0.0


class Inferential(Strategy):
    """Dual-rate inferential control (Fig. 2): a model fills the samples that are not measured."""

    name = 'ic'

    def __init__(self, GR, model_T, realign: bool = False):
        super().__init__()
        self.controller = DiscreteBlock(GR)
        self.model = DiscreteBlock(model_T)
        if not self.model.strictly_proper:
            raise ValueError('the IC model must be strictly proper')
        self.realign = realign
        self.offset = 0.0
        if realign:
            self.name = 'ic-realign'

    def update(self, r: float, y: float | None) -> float:
        y_model = self.model.free_output()
        if y is None:
            self.missing += 1
            y_used = y_model + self.offset
        else:
            y_used = y
            if self.realign:
                self.offset = y - y_model
        e = r - y_used
        u = self.controller.step(e)
        self.model.step(u)
        self.signals = {'y_used': y_used, 'y_model': y_model, 'e': e}
        return u

    def reset(self) -> None:
        super().reset()
        self.controller.reset()
        self.model.reset()
        self.offset = 0.0


class MBDR(Strategy):
    """Model-based dual-rate control (Fig. 3): G1 at N*T, hold H^{NT,T}, G2 at T."""

    name = 'mbdr'

    def __init__(self, G1, G2, N: int):
        super().__init__()
        self.slow = DiscreteBlock(G1)
        self.fast = DiscreteBlock(G2)
        self.N = N
        self.k = 0
        self.v = 0.0
        self.ignored = 0

    def update(self, r: float, y: float | None) -> float:
        if on_slow_grid(self.k, self.N):
            if y is None:
                self.missing += 1
            else:
                self.v = self.slow.step(r - y)
        elif y is not None:
            self.ignored += 1
        self.k += 1
        u = self.fast.step(self.v)
        self.signals = {'v': self.v}
        return u

    def reset(self) -> None:
        super().reset()
        self.slow.reset()
        self.fast.reset()
        self.k = 0
        self.v = 0.0
        self.ignored = 0




def make_strategy(name: str, controllers: Controllers) -> Strategy:
    """The strategy ``name`` (one of STRATEGIES) running ``controllers`` (``Design.controllers``)."""
    c = controllers
    if name == 'fast':
        return FastPI(c.GR)
    if name in ('ic', 'ic-realign'):
        return Inferential(c.GR, c.model_T, realign=name == 'ic-realign')
    if name == 'mbdr':
        if c.G1 is None or c.G2 is None:
            raise ValueError('these controllers have no usable MBDR pair (see the design\'s mbdr_problem)')
        return MBDR(c.G1, c.G2, c.N)
    raise ValueError(f'unknown strategy {name!r} (expected one of {", ".join(STRATEGIES)})')

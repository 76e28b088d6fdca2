"""The accepted range of every numeric input, one definition read by the loop-file and scenario validators,
the command line and the nodes' parameter descriptors, so that a file the validator accepts starts the
nodes, and a value a node refuses is refused before anything starts. No import."""

__all__ = ['PERIOD_S', 'RATIO_N', 'DURATION_S', 'SEED', 'COEFFICIENT', 'KP', 'TI_S', 'TD_S', 'MAX_STEPS',
           'QFT_MAX_N', 'within']

PERIOD_S = (1e-4, 10.0)          # the fast period T, s
RATIO_N = (1, 1000)              # N: the output is measured every N T
DURATION_S = (0.0, 1e7)          # a run's duration (limit), s; 0 excluded
SEED = (0, 2**31 - 1)            # seeds of the loss draws
COEFFICIENT = 1e9                # |c| of a transfer function's coefficients over its leading denominator one
KP = 1e6                         # |Kp|
TI_S = (1e-6, float('inf'))      # Ti, s (inf: no integral action)
TD_S = (0.0, 100.0)              # Td, s
MAX_STEPS = 1_000_000            # fast periods of one `dr-ugv simulate`
QFT_MAX_N = 50                   # N of the QFT gain scan (its lifted loops lose precision beyond)


def within(value: float, bounds: tuple[float, float], low_open: bool = False) -> bool:
    """``value`` in [low, high] (``low_open``: (low, high])."""
    low, high = bounds
    return (value > low if low_open else value >= low) and value <= high

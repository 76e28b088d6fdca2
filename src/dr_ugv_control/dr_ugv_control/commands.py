"""``dr-ugv design`` and ``dr-ugv simulate``: the control core from the command line."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dr_ugv_base.limits import FREQUENCY_RAD_S, MAX_STEPS, SIGNAL, finite_number, within
from dr_ugv_control.names import STRATEGIES

__all__ = ['add_subcommands', 'core_errors', 'output_file', 'ArgumentParser']
# The command modules import the core (python-control, scipy, rclpy) in their handlers, not at import:
# `dr-ugv --help` and an argument error answer without waiting for them.


def core_errors() -> tuple[type[Exception], ...]:
    """The errors that a command reports as one line: bad input (files, keys, designs) and files that cannot
    be written."""
    from dr_ugv_base.errors import InputError
    return (InputError, OSError)


class ArgumentParser(argparse.ArgumentParser):
    """argparse's, which also says how to give an option a value that starts with '-' (a negative
    number): argparse takes such a value for an option."""

    def error(self, message: str):
        if message.endswith('expected one argument'):
            message += " (a value that starts with '-' goes after '=', e.g. --disturbance=-1,2)"
        super().error(message)


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'design', help='synthesize G_R^T and the MBDR pair G1^{NT}, G2^T for a loop file',
        description='Discretize the controller (PID [49]) and synthesize the MBDR controller: '
                    'G1 = 1/(1 - M^{NT}) at N*T and G2 = M^T/G_m^T (model-matching) or '
                    'G_R^T/(1 + G_R^T G_m^T) (ripple-free) at T, with M = G_R G_m/(1 + G_R G_m).')
    p.add_argument('loop', help='loop file (YAML)')
    p.add_argument('--json', action='store_true', help='print {"GR", "G1", "G2"} as {num, den, dt}')
    p.add_argument('--controllers-out', metavar='YAML', type=output_file,
                   help='write the controllers file that a wheel_controller node runs on numpy alone '
                        '(parameter controllers_file)')
    p.set_defaults(func=_design)

    p = sub.add_parser(
        'simulate', help='simulate one wheel-speed loop (fast, IC or MBDR) on the fast grid',
        description='Closed-loop simulation at the fast period T: y(k) = plant output at kT + d(kT); '
                    'fast measures every sample, IC and MBDR every N-th (k mod N = 0).')
    p.add_argument('loop', help='loop file (YAML)')
    p.add_argument('--strategy', choices=STRATEGIES, required=True)
    p.add_argument('--steps', type=_steps, required=True, metavar='K',
                   help=f'number of fast periods (at most {MAX_STEPS})')
    p.add_argument('--reference', default='step', metavar='step[:A]',
                   help='reference r(kT): a step of amplitude A (default 1)')
    p.add_argument('--disturbance', default=None, metavar='A,omega',
                   help='output disturbance d(t) = A sin(omega t), omega in rad/s')
    p.add_argument('--plot', metavar='PNG', type=output_file, help='write the step response figure')
    p.add_argument('--json', action='store_true', help='print {"t", "r", "y", "u"}')
    p.set_defaults(func=_simulate)


def _design(args) -> int:
    import numpy as np

    from dr_ugv_control.controllers import save_controllers
    from dr_ugv_control.loopfile import load_loop
    from dr_ugv_control.synthesis import design
    d = design(load_loop(args.loop))
    c = d.controllers
    if args.controllers_out:
        save_controllers(c, args.controllers_out)
    tfs = {'GR': c.GR, 'G1': c.G1, 'G2': c.G2}
    if args.json:
        print(json.dumps({k: tf.as_dict() if tf is not None else None for k, tf in tfs.items()}))
    else:
        for name, tf in zip(('G_R^T', 'G1^NT', 'G2^T'), tfs.values(), strict=True):
            if tf is not None:
                j = tf.as_dict()
                print(f'{name} (dt = {j["dt"]:g} s): num {np.round(j["num"], 6).tolist()} '
                      f'den {np.round(j["den"], 6).tolist()}')
    if d.mbdr_problem is not None:     # the fast and IC loops are still designed
        print(f'dr-ugv design: no MBDR pair: {d.mbdr_problem}', file=sys.stderr)
    return 0


def _simulate(args) -> int:
    import numpy as np

    from dr_ugv_control.loopfile import load_loop
    from dr_ugv_control.simulate import simulate
    spec = load_loop(args.loop)
    K = args.steps
    t = np.arange(K) * spec.T
    r = np.full(K, _step_amplitude(args.reference))
    d = np.zeros(K)
    if args.disturbance is not None:
        amplitude, omega = _pair(args.disturbance, '--disturbance')
        d = amplitude * np.sin(omega * t)
    res = simulate(spec, args.strategy, K, r=r, d=d)
    if args.plot:
        from dr_ugv_control.plots import plot_time_responses
        plot_time_responses([res], args.plot, title=f'{spec.source}: {args.strategy}')
    if args.json:
        print(json.dumps(res.as_json()))
    else:
        print(f'{args.strategy}: y(end) = {res.y[-1]:.6g}, max y = {res.y.max():.6g}, '
              f'max |u| = {np.abs(res.u).max():.6g}, measured samples = {int(res.measured.sum())}/{K}')
    return 0


def _steps(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a whole number, got {text!r}') from None
    if not 1 <= value <= MAX_STEPS:
        raise argparse.ArgumentTypeError(f'must be in [1, {MAX_STEPS}] fast periods, got {value}')
    return value


def output_file(text: str) -> Path:
    """An argparse type for a file to write: its folder must exist (checked before any work is done)."""
    path = Path(text)
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f'{text}: the folder {path.parent} does not exist (create it first)')
    if path.is_dir():
        raise argparse.ArgumentTypeError(f'{text}: is a folder, not a file')
    return path


def _step_amplitude(text: str) -> float:
    kind, _, amp = text.partition(':')
    if kind != 'step':
        raise argparse.ArgumentTypeError(f'--reference: expected step or step:A, got {text!r}')
    return _finite(amp, '--reference', SIGNAL) if amp else 1.0


def _pair(text: str, option: str) -> tuple[float, float]:
    parts = text.split(',')
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f'{option}: expected two numbers A,omega, got {text!r}')
    return _finite(parts[0], option, SIGNAL), _finite(parts[1], option, FREQUENCY_RAD_S)


def _finite(text: str, option: str, bounds: tuple[float, float]) -> float:
    """A number of the command line in ``bounds`` (limits.py), or the option's one-line error."""
    try:
        value = finite_number(float(text))
    except ValueError as exc:
        why = str(exc) if 'subnormal' in str(exc) else f'must be a finite number, got {text!r}'
        raise argparse.ArgumentTypeError(f'{option}: {why}') from None
    if not within(value, bounds):
        raise argparse.ArgumentTypeError(f'{option}: must be in [{bounds[0]:g}, {bounds[1]:g}], got {text!r}')
    return value

"""``dr-ugv analyze``, ``dr-ugv qft`` and ``dr-ugv paper``: the analysis from the command line."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

from dr_ugv_control.commands import output_file
from dr_ugv_control.names import ANALYSIS_STRATEGIES

__all__ = ['add_subcommands']

INPUTS = ('reference', 'disturbance')


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'analyze', help='lifted closed loop: spectral radius and DR frequency response',
        description='Lift the closed loop of one strategy at T0 = N T (real plant of the loop file) and '
                    'print its spectral radius and the DR frequency response (eq. 5) from r, or an output '
                    'disturbance d, to y, both on the fast grid.')
    p.add_argument('loop', help='loop file (YAML)')
    p.add_argument('--strategy', choices=ANALYSIS_STRATEGIES, required=True)
    p.add_argument('--input', choices=INPUTS, default='reference', help='r (default) or d to y')
    p.add_argument('--omega', type=_omega_list, metavar='w1,w2,...',
                   help='frequencies in rad/s (default: 200 log-spaced up to π/T)')
    p.add_argument('--json', action='store_true',
                   help='print {"spectral_radius", "stable", "freqresp": {"omega", "re", "im"}}')
    p.add_argument('--plot', metavar='PNG', type=output_file,
                   help='write the DR Bode figure (Y/R and Y/D, with aliases)')
    p.set_defaults(func=_analyze)

    p = sub.add_parser(
        'qft', help='QFT analysis: bounds |1+L| >= mu and |1+L| >= 1/delta(w), open loops, gain scan',
        description='QFT analysis of the DR loops (paper sec. 4.2). L = 1/S - 1 with S the DR response of '
                    'Y/D at the input frequency; specs |1+L| >= mu (GM = 1/(1-mu), PM = 2 asin(mu/2)) and '
                    '|1+L| >= 1/delta(w), delta(w) = w/w0, checked with the real plant.')
    p.add_argument('loop', help='loop file (YAML)')
    p.add_argument('--mu', type=float, required=True, help='robust stability bound, 0 < mu < 1')
    p.add_argument('--delta-w0', type=float, required=True, help='w0 of delta(w) = w/w0 (rad/s)')
    p.add_argument('--strategy', choices=ANALYSIS_STRATEGIES, action='append',
                   help='strategy to analyse (repeatable; default all three)')
    p.add_argument('--omega', type=_omega_list, metavar='w1,w2,...',
                   help='QFT frequencies in rad/s (default: 8 log-spaced up to 0.9 π/T)')
    p.add_argument('--plot', metavar='PNG', type=output_file, help='write the Nichols chart with the bounds')
    p.add_argument('--json', action='store_true', help='print the analysis as JSON')
    p.set_defaults(func=_qft)

    p = sub.add_parser(
        'paper', help="regenerate the paper's Figs. 10-20 and 22 and a claim-by-claim report",
        description='Simulate and analyse the examples of the paper from their loop files; write PNG figures '
                    'and report.md into DIR.')
    p.add_argument('--out', required=True, metavar='DIR')
    p.add_argument('--loops', metavar='DIR', help='directory of the example loop files '
                                                  '(default: the installed share/dr_ugv_control/loops)')
    p.set_defaults(func=_paper)


def _omega_list(text: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(',')])
    except ValueError:
        raise argparse.ArgumentTypeError(f'--omega: expected comma-separated numbers, got {text!r}') from None
    if values.size == 0 or not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise argparse.ArgumentTypeError(f'--omega: frequencies must be finite and > 0 rad/s, got {text!r}')
    return values


def _check_nyquist(omega: np.ndarray, T: float) -> None:
    if np.any(omega > math.pi / T * (1 + 1e-12)):
        raise argparse.ArgumentTypeError(f'--omega: frequencies must be <= π/T = {math.pi / T:.6g} rad/s '
                                         '(the fast Nyquist frequency)')


def _analyze(args) -> int:
    from dr_ugv_control.drfreq import loop_freqresp
    from dr_ugv_control.lifting import spectral_radius
    from dr_ugv_control.loopfile import load_loop
    from dr_ugv_control.loops import loop_parts, periodic_loop
    from dr_ugv_control.synthesis import design
    d = design(load_loop(args.loop)).require(args.strategy)
    omega = args.omega if args.omega is not None else np.logspace(-3, 0, 200) * math.pi / d.T
    _check_nyquist(omega, d.T)
    parts = loop_parts(d, 'real')
    rho = spectral_radius(periodic_loop(parts, args.strategy))
    fr = loop_freqresp(parts, args.strategy, args.input, omega)
    if args.plot:
        from dr_ugv_control.plots import plot_dr_bode
        resp = {args.strategy: {inp: loop_freqresp(parts, args.strategy, inp, omega) for inp in INPUTS}}
        plot_dr_bode(resp, args.plot, d.T, d.N, f'{args.loop}: {args.strategy}')
    if args.json:
        print(json.dumps({'spectral_radius': rho, 'stable': bool(rho < 1),
                          'freqresp': {'omega': omega.tolist(), 're': fr.fundamental.real.tolist(),
                                       'im': fr.fundamental.imag.tolist()}}))
    else:
        print(f'{args.strategy}: spectral radius at T0 = {d.N * d.T:g} s: {rho:.6g} '
              f'({"stable" if rho < 1 else "unstable"})')
        for w, g in zip(omega, fr.fundamental, strict=True):
            db = 20 * math.log10(max(abs(g), 1e-300))
            print(f'  ω = {w:10.5g} rad/s  |Y/{"R" if args.input == "reference" else "D"}| = '
                  f'{db:8.3f} dB  phase = {math.degrees(np.angle(g)):8.2f}°')
    return 0


def _qft(args) -> int:
    from dr_ugv_base.limits import FREQUENCY_RAD_S, QFT_MAX_N, within
    from dr_ugv_control.loopfile import LoopFileError, load_loop
    from dr_ugv_control.qft import Spec, analyze_strategy, gain_scan, margins_from_mu
    from dr_ugv_control.synthesis import design
    gains = np.logspace(-2, 3, 101)
    if not 0 < args.mu < 1:
        raise argparse.ArgumentTypeError(f'--mu: must be in (0, 1), got {args.mu}')
    if not within(args.delta_w0, FREQUENCY_RAD_S, low_open=True):
        raise argparse.ArgumentTypeError(f'--delta-w0: must be in (0, {FREQUENCY_RAD_S[1]:g}] rad/s, got '
                                         f'{args.delta_w0}')
    spec = load_loop(args.loop)
    if spec.N > QFT_MAX_N:
        raise LoopFileError(spec.source, 'N', f'{spec.N}: the QFT analysis takes N <= {QFT_MAX_N} (its '
                                              'lifted loops lose precision beyond)')
    d = design(spec)
    omega = args.omega if args.omega is not None else np.logspace(-2.5, 0, 8) * 0.9 * math.pi / d.T
    _check_nyquist(omega, d.T)
    spec = Spec(args.mu, args.delta_w0)
    strategies = tuple(dict.fromkeys(args.strategy or ANALYSIS_STRATEGIES))
    if args.strategy:
        for s in strategies:
            d.require(s)
    else:   # all by default: the MBDR loop only where it exists
        strategies = tuple(s for s in strategies if s != 'mbdr' or d.mbdr_problem is None)
    res = {s: analyze_strategy(d, s, spec, omega) for s in strategies}
    scans = {s: gain_scan(d, s, spec, omega, gains) for s in strategies}
    mg = margins_from_mu(args.mu)
    if args.plot:
        from dr_ugv_control.paper import nichols_panel
        from dr_ugv_control.plots import plot_nichols_qft
        plot_nichols_qft([nichols_panel(d, s, omega, s.upper()) for s in strategies], spec, omega, args.plot,
                         f'{args.loop}: μ = {args.mu:g}, δ(ω) = ω/{args.delta_w0:g}')
    if args.json:
        out = {'mu': args.mu, 'delta_w0': args.delta_w0,
               'margins': {'gm': mg.gm, 'gm_db': mg.gm_db, 'pm_deg': mg.pm_deg}, 'omega': omega.tolist(),
               'strategies': {}}
        for s, r in res.items():
            out['strategies'][s] = {
                'spectral_radius': {'nominal': r.rho_nominal, 'real': r.rho_real},
                'stable': bool(r.rho_real < 1),
                'L_nominal': {'re': r.L_nominal.real.tolist(), 'im': r.L_nominal.imag.tolist()},
                'L_real': {'re': r.L_real.real.tolist(), 'im': r.L_real.imag.tolist()},
                'margin_ok': r.margin_ok.tolist(), 'disturbance_ok': r.disturbance_ok.tolist(),
                'gain_ranges': scans[s].ranges()}
        print(json.dumps(out))
        return 0
    print(f'|1+L| >= μ = {args.mu:g}: GM >= {mg.gm:.4g} ({mg.gm_db:.2f} dB), PM >= {mg.pm_deg:.2f}°; '
          f'|1+L| >= 1/δ(ω), δ(ω) = ω/{args.delta_w0:g}')
    print('strategy  ρ(real)   ' + ''.join(f'{w:>11.4g}' for w in omega))
    for s, r in res.items():
        cells = ''.join(f'{("M" if m else "·") + ("D" if q else "·"):>4}{abs(1 + L):7.3f}'
                        for m, q, L in zip(r.margin_ok, r.disturbance_ok, r.L_real, strict=True))
        print(f'{s:<9} {r.rho_real:8.4f}  {cells}')
        ranges = ', '.join(f'[{a:.3g}, {b:.3g}]' for a, b in scans[s].ranges()) or 'none'
        print(f'          gains meeting both specs and stable: {ranges}')
    print('cells: M = margin met, D = disturbance spec met, then |1+L| with the real plant')
    return 0


def _paper(args) -> int:
    from dr_ugv_control.paper import reproduce
    claims = reproduce(args.out, args.loops)
    for c in claims:
        print(f'[{c.verdict:>9}] {c.where}: {c.found}')
    print(f'figures and report.md written to {args.out}')
    return 0

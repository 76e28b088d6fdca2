"""What a study gives: the table (Parquet and CSV), the maps (PNG) and report.md, all from the rows alone.

The maps return the values they draw, so that a test can hold them against the table. No ROS.
"""
from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dr_ugv_control.supervisor import LOST_IN_A_ROW, MAX_SAMPLE_AGE
from dr_ugv_experiments.study.evaluate import QFT_SPEC

__all__ = ['write_table', 'paired', 'verdict', 'win_rate', 'plot_xte_ratio', 'plot_stability',
           'energy_saved', 'plot_energy', 'write_report', 'factorial_effects', 'plot_unmodelled',
           'example_coordinates', 'varies_unmodelled', 'PAPER_POWER_CUT',
           'BOTH', 'IC_FAILED', 'MBDR_FAILED', 'NEITHER']

PAPER_POWER_CUT = 0.27      # "27 % less power from N = 1 to 3" (the paper's conclusion)
# A draw's class, like for like: both reached the goal (their tracking is compared), one failed (it loses),
# both failed (no verdict: their cross-track errors cover different stretches of the path).
BOTH, IC_FAILED, MBDR_FAILED, NEITHER = 'both reached the goal', 'IC failed', 'MBDR failed', 'both failed'


def write_table(rows: Sequence[dict[str, Any]], out: Path) -> tuple[Path, Path]:
    """``study.parquet`` (pyarrow) and ``study.csv``: one row per point."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    columns = list(rows[0])
    table = pa.Table.from_pylist([dict(r) for r in rows])
    pq.write_table(table, out / 'study.parquet')
    with open(out / 'study.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, columns)
        w.writeheader()
        w.writerows(rows)
    return out / 'study.parquet', out / 'study.csv'


def paired(rows: Sequence[dict[str, Any]], a: str = 'ic', b: str = 'mbdr') -> list[tuple[dict, dict]]:
    """The draws' (row of ``a``, row of ``b``) pairs: the same point run with both strategies."""
    by = {(r['point'], r['strategy']): r for r in rows if not r['question']}
    return [(by[(i, a)], by[(i, b)]) for (i, s) in sorted(by) if s == a and (i, b) in by]


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path, tight: bool = True) -> None:
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)


def _over(x: float, y: float) -> float:
    """x / y; NaN where either is not a number or y is 0 (an exact track: no ratio)."""
    return x / y if y and math.isfinite(x) and math.isfinite(y) else math.nan


def _median(values: list[float]) -> float:
    """The median of the finite values (NaN, silently, where there is none)."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def _cell(value: float, spec: str, unit: str) -> str:
    """A table cell: the value with its unit, or '–' where there is no number (no draw gives one)."""
    return f'{value:{spec}}{unit}' if math.isfinite(value) else '–'


def _ratio(ic: dict, mbdr: dict) -> float:
    """xte RMS of IC over MBDR's (> 1: MBDR tracks better); NaN where a run has no figure."""
    return _over(ic['xte_rms_m'], mbdr['xte_rms_m'])


def verdict(ic: dict, mbdr: dict) -> tuple[str, str | None]:
    """A draw's class and winner ('ic', 'mbdr', or None: no verdict, or equal tracking), like for like:
    where both reach the goal the smaller cross-track error RMS wins; where one fails, it loses."""
    a, b = ic['goal_reached'] is True, mbdr['goal_reached'] is True
    if a and b:
        r = _ratio(ic, mbdr)
        return BOTH, 'mbdr' if r > 1 else 'ic' if r < 1 else None
    if a or b:
        return (MBDR_FAILED, 'ic') if a else (IC_FAILED, 'mbdr')
    return NEITHER, None


def win_rate(wins: int, n: int) -> tuple[float, float, float]:
    """The share ``wins / n`` and its 95 % Wilson score interval (scipy); NaNs for no draws."""
    if n == 0:
        return math.nan, math.nan, math.nan
    from scipy.stats import binomtest
    ci = binomtest(wins, n).proportion_ci(confidence_level=0.95, method='wilson')
    return wins / n, float(ci.low), float(ci.high)


def _rate_cell(wins: int, n: int) -> str:
    share, lo, hi = win_rate(wins, n)
    return '–' if n == 0 else f'{100 * share:.0f} % ({100 * lo:.0f}–{100 * hi:.0f} %)'


def plot_xte_ratio(rows: Sequence[dict[str, Any]], path: Path) -> dict[int, np.ndarray]:
    """Per N, the draws over (gain ratio, time-constant ratio) coloured by log2(xte IC / xte MBDR); a cross
    where either loop is unstable. Returns, per N, the drawn (gain ratio, tau ratio, ratio) rows."""
    import matplotlib.ticker
    plt = _pyplot()
    pairs = paired(rows)
    Ns = sorted({ic['N'] for ic, _ in pairs})
    data = {N: np.array([(ic['gain_ratio'], ic['tau_ratio'], _ratio(ic, mb)) for ic, mb in pairs
                         if ic['N'] == N], dtype=float).reshape(-1, 3) for N in Ns}
    cols = min(5, max(len(Ns), 1))
    fig, axes = plt.subplots(math.ceil(len(Ns) / cols) or 1, cols, figsize=(3.2 * cols, 3.0 * math.ceil(
        len(Ns) / cols) + 0.6), squeeze=False, sharex=True, sharey=True)
    sc = None
    for ax, N in zip(axes.flat, Ns, strict=False):
        d = data[N]
        unstable = np.array([not (ic['stable'] is True and mb['stable'] is True)
                             for ic, mb in pairs if ic['N'] == N], dtype=bool)
        sc = ax.scatter(d[~unstable, 0], d[~unstable, 1], c=np.log2(d[~unstable, 2]), cmap='RdBu',
                        vmin=-3, vmax=3, s=28, edgecolors='k', linewidths=0.3)
        ax.scatter(d[unstable, 0], d[unstable, 1], marker='x', c='k', s=22)
        ax.plot([1], [1], marker='*', c='gold', ms=10, mec='k')
        ax.set(xscale='log', yscale='log', title=f'N = {N}')
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(matplotlib.ticker.FixedLocator([0.5, 1, 2]))
            axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter('%g'))
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    for ax in axes.flat[len(Ns):]:
        ax.axis('off')
    for ax in axes[-1]:
        ax.set_xlabel('model gain / real')
    for ax in axes[:, 0]:
        ax.set_ylabel('model τ / real')
    if sc is not None:
        fig.colorbar(sc, ax=axes, label='log2(xte IC / xte MBDR): > 0 MBDR better', shrink=0.8)
    fig.suptitle('Cross-track error, IC over MBDR (× : a loop unstable; ★: no model error)')
    _save(fig, path, tight=False)
    return data


def plot_stability(rows: Sequence[dict[str, Any]], path: Path) -> dict[str, np.ndarray]:
    """Each draw's spectral radius (lifted loop, real plant) over N, per strategy: over one metaperiod N T
    (left) and per fast period T, its N-th root (right: comparable across N), with the stability boundary
    1. Returns, per strategy, the drawn (N, rho, rho per period) rows."""
    fig, axes = _pyplot().subplots(1, 2, figsize=(11, 3.8), sharey=False)
    data = {}
    strategies = sorted({r['strategy'] for r in rows if not r['question']})
    for j, s in enumerate(strategies):
        data[s] = np.array([(r['N'], r['spectral_radius'], r['spectral_radius_per_period']) for r in rows
                            if not r['question'] and r['strategy'] == s], dtype=float).reshape(-1, 3)
        offset = (j - (len(strategies) - 1) / 2) * 0.15            # side by side at each N
        for ax, col in zip(axes, (1, 2), strict=True):
            ax.scatter(data[s][:, 0] + offset, data[s][:, col], s=14, alpha=0.7, label=s.upper())
    for ax, what in zip(axes, ('over one metaperiod N T', 'per fast period T (its N-th root)'), strict=True):
        ax.axhline(1.0, color='k', lw=1.2, ls='--', label='stability boundary')
        ax.set(xlabel='N', ylabel='spectral radius', title=f'Spectral radius {what}')
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle('Each draw\'s loop (< 1: stable)')
    _save(fig, path)
    return data


def varies_unmodelled(rows: Sequence[dict[str, Any]]) -> bool:
    """Whether the draws give the real servo dynamics its model lacks (an extra pole, a delay)."""
    return any(r.get('lag_ratio', 0) or r.get('delay', 0) for r in rows if not r['question'])


def example_coordinates(loops_dir: Path | None = None) -> dict[str, tuple[int, float]]:
    """Where the paper's Examples 1 and 2 sit on the unmodelled-dynamics map, from their loop files: the
    real plant's transport delay (its poles at z = 0 beyond the model's, fast periods) and its extra fast
    pole (the time constant of a real pole faster than every model pole, over the model's slowest; 0:
    none)."""
    from dr_ugv_control.loopfile import load_loop
    from dr_ugv_control.paper import EXAMPLES, default_loops_dir
    out = {}
    for name in ('example1', 'example2'):
        model_file, real_file, _ = EXAMPLES[name]
        model, real = (load_loop(Path(loops_dir or default_loops_dir()) / f).plant for f in (model_file,
                                                                                           real_file))
        (model_zeros, model_taus), (real_zeros, real_taus) = (_poles(g) for g in (model, real))
        fast = [t for t in real_taus if t < min(model_taus) * (1 - 1e-9)]
        out[name] = (real_zeros - model_zeros, min(fast) / max(model_taus) if fast else 0.0)
    return out


def _poles(g) -> tuple[int, list[float]]:
    """A plant's poles at z = 0 (each a period of delay) and the time constants (s) of the others."""
    poles = g.poles()
    return (int(sum(abs(p) < 1e-12 for p in poles)),
            [_time_constant(p, g.dt) for p in poles if abs(p) >= 1e-12])


def _time_constant(pole: complex, dt: float) -> float:
    """A pole's time constant (s): -1/Re(s) of a continuous one, -dt/ln|z| of a discrete one."""
    return -dt / math.log(abs(pole)) if dt else -1 / pole.real


def _peak_gap(ic: dict, mb: dict) -> float:
    """MBDR's sensitivity peak less IC's (dB): > 0, IC's loop keeps the larger stability margin."""
    return mb['sensitivity_peak_dB'] - ic['sensitivity_peak_dB']


def plot_unmodelled(rows: Sequence[dict[str, Any]], path: Path) -> dict[int, np.ndarray]:
    """Per N, each draw at (transport delay, extra pole's time constant over tau), coloured by MBDR's
    sensitivity peak less IC's (dB: > 0, IC keeps the larger margin), ringed where MBDR's loop is unstable,
    squared where IC's is, and lettered with the H path's like-for-like winner; the paper's Examples 1 and 2
    placed by their loop files. Returns, per N, the drawn (delay, lag ratio, peak gap) rows."""
    plt = _pyplot()
    pairs = paired(rows)
    Ns = sorted({ic['N'] for ic, _ in pairs})
    examples = example_coordinates()
    fig, axes = plt.subplots(1, len(Ns), figsize=(4.4 * len(Ns) + 1.2, 4.2), squeeze=False, sharey=True)
    data, sc = {}, None
    for ax, N in zip(axes[0], Ns, strict=True):
        sel = [(ic, mb) for ic, mb in pairs if ic['N'] == N]
        data[N] = np.array([(ic['delay'], ic['lag_ratio'], _peak_gap(ic, mb)) for ic, mb in sel],
                           dtype=float).reshape(-1, 3)
        d = data[N]
        sc = ax.scatter(d[:, 0], d[:, 1], c=d[:, 2], cmap='RdBu_r', vmin=-20, vmax=20, s=150, edgecolors='k',
                        linewidths=0.4, zorder=2)
        for j, (marker, label) in enumerate((('o', 'MBDR unstable'), ('s', 'IC unstable'))):
            on = np.array([sel_[1 - j]['stable'] is not True for sel_ in sel], dtype=bool)
            ax.scatter(d[on, 0], d[on, 1], marker=marker, s=420, facecolors='none', edgecolors='k',
                       linewidths=1.2, label=label, zorder=1)
        for (x, y, _), (ic, mb) in zip(d, sel, strict=True):
            winner = verdict(ic, mb)[1]
            ax.annotate({'ic': 'I', 'mbdr': 'M'}.get(winner, '·'), (x, y), ha='center', va='center',
                        fontsize=7,
                        zorder=3)
        for j, (name, (delay, lag)) in enumerate(examples.items()):
            ax.scatter([delay], [lag], marker='o', s=330, facecolors='none', edgecolors='gold',
                       linewidths=2.5, zorder=3, label='the paper\'s examples' if j == 0 else None)
            ax.annotate(f'Ex. {name[-1]}', (delay, lag), textcoords='offset points', xytext=(9, 10),
                        fontsize=8, fontweight='bold')
        ax.set(xlabel='transport delay (fast periods)', title=f'N = {N}')
        ax.margins(0.15)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel('extra pole\'s time constant / τ')
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='lower center', ncol=3, fontsize=8, markerscale=0.5)
    if sc is not None:
        fig.colorbar(sc, ax=axes, label='MBDR\'s sensitivity peak less IC\'s (dB)', shrink=0.9)
    fig.suptitle('What the model lacks: > 0 (red), IC\'s loop keeps more margin; letters: the H path\'s '
                 'winner', fontsize=10)
    fig.subplots_adjust(bottom=0.25, top=0.86, left=0.08, right=0.78)
    _save(fig, path, tight=False)
    return data


def energy_saved(rows: Sequence[dict[str, Any]], reference: str = 'fast') -> list[dict[str, Any]]:
    """Per draw and strategy: the share of the total (and of the sensor's) energy saved against the
    reference loop of the same draw (its N = 1 run), and the cross-track error of both."""
    ref = {r['point']: r for r in rows if not r['question'] and r['strategy'] == reference}
    out = []
    for r in rows:
        base = ref.get(r['point'])
        if r['question'] or r['strategy'] == reference or base is None:
            continue
        out.append({'strategy': r['strategy'], 'N': r['N'],
                    'total_saved': 1 - _over(r['total_energy_J'], base['total_energy_J']),
                    'sensor_saved': 1 - _over(r['sensor_energy_J'], base['sensor_energy_J']),
                    'xte_ratio': _over(r['xte_rms_m'], base['xte_rms_m'])})
    return out


def plot_energy(rows: Sequence[dict[str, Any]], path: Path) -> dict[str, dict[str, tuple]]:
    """Over N, per strategy, the medians over the draws of the sensor and the total energy saved against
    the fast loop at N = 1 of the same draw, and of the cross-track error over its: the saving's cost."""
    saved = energy_saved(rows)
    fig, (a1, a2) = _pyplot().subplots(1, 2, figsize=(10, 3.8))
    data: dict[str, dict[str, tuple]] = {}
    for s in sorted({r['strategy'] for r in saved}):
        sel = [r for r in saved if r['strategy'] == s]
        Ns = np.array(sorted({r['N'] for r in sel}))
        med = {k: np.array([np.nanmedian([r[k] for r in sel if r['N'] == N]) for N in Ns])
               for k in ('sensor_saved', 'total_saved', 'xte_ratio')}
        data[s] = {k: (Ns, v) for k, v in med.items()}
        line, = a1.plot(Ns, 100 * med['sensor_saved'], marker='o', label=f'{s.upper()} sensor')
        a1.plot(Ns, 100 * med['total_saved'], marker='s', ls='--', color=line.get_color(),
                label=f'{s.upper()} total')
        a2.plot(Ns, med['xte_ratio'], marker='o', label=s.upper())
    a1.set(xlabel='N', ylabel='% saved', title='Energy saved against the fast loop at N = 1 (median)')
    a2.set(xlabel='N', ylabel='× the fast loop\'s', yscale='log', title='Cross-track error RMS: the cost')
    a2.axhline(1.0, color='k', lw=0.8)
    for a in (a1, a2):
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    _save(fig, path)
    return data


def write_report(rows: Sequence[dict[str, Any]], out: Path, name: str) -> Path:
    """report.md: where MBDR beats IC, where not and why, and the two questions, with numbers."""
    pairs = paired(rows)
    lines = (_where_mbdr_wins(pairs, name) + _factorial(pairs) + _where_ic_wins(pairs) + _unmodelled(rows)
             + _watchdog_table(rows) + _energy_table(rows) + _question1(rows) + _question2(rows))
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return path


def _where_mbdr_wins(pairs: list, name: str) -> list[str]:
    """Like for like, by the conditions present: the share of the draws where both reach the goal in which
    MBDR tracks better, and the draws where one or both fail."""
    model_error = lambda r: abs(math.log(r['gain_ratio'])) > math.log(1.2) \
        or abs(math.log(r['tau_ratio'])) > math.log(1.2)                              # noqa: E731
    losses = lambda r: r['loss'] > 0.05                                               # noqa: E731
    disturbed = lambda r: r['disturbance'] > 0.1                                      # noqa: E731
    lines = [f'# Study {name}: where does MBDR beat IC?', '',
             f'{len(pairs)} draws, each run with IC and MBDR (and the fast loop at N = 1 as the yardstick), '
             'judged like for like: where both reach the goal, the smaller cross-track error RMS over the H '
             'path wins; where one does not, it loses; where neither does, there is no verdict (their errors '
             'cover different stretches of the path). Shares with their 95 % Wilson intervals. Maps: '
             '`xte_ratio.png`, `stability.png`, `energy.png`; every figure is in `study.csv` / '
             '`study.parquet`.', '',
             *_class_header('draws with')]
    for label, cond in (('any values', lambda r: True), ('sample losses (> 5 %)', losses),
                        ('a disturbance (> 0.1 rad/s)', disturbed), ('model error (> 20 %)', model_error),
                        ('all three (the paper\'s conditions)', lambda r: losses(r) and disturbed(r)
                         and model_error(r)),
                        ('none of them', lambda r: not (losses(r) or disturbed(r) or model_error(r)))):
        lines.append(_class_row(label, [verdict(ic, mb) for ic, mb in pairs if cond(ic)]))
    return lines + _goal_failures(pairs)


def _class_header(label: str) -> list[str]:
    """The head of a table of :func:`_class_row` rows."""
    return [f'| {label} | draws | {BOTH}: MBDR better | {IC_FAILED} | {MBDR_FAILED} | {NEITHER} |',
            '|---|---|---|---|---|---|']


def _class_row(label: str, judged: list[tuple[str, str | None]]) -> str:
    """A table row: the draws, MBDR's like-for-like win rate, and the draws where one or both fail."""
    count = {c: sum(1 for k, _ in judged if k == c) for c in (BOTH, IC_FAILED, MBDR_FAILED, NEITHER)}
    wins = sum(1 for k, w in judged if k == BOTH and w == 'mbdr')
    return (f'| {label} | {len(judged)} | {_rate_cell(wins, count[BOTH])} of {count[BOTH]} | '
            f'{count[IC_FAILED]} | {count[MBDR_FAILED]} | {count[NEITHER]} |')


def factorial_effects(pairs: list, factors: Sequence[str], reps: int = 2000, seed: int = 0) \
        -> dict[tuple[str, ...], tuple[float, float, float]]:
    """The effects of a 2^k design on MBDR's like-for-like win rate (draws where both reach the goal), in
    percentage points: for each set of factors, the mean rate of the cells where an even number of them is
    off minus that of the others (a main effect for one factor, an interaction for more), with a 95 %
    bootstrap interval (the draws resampled within each cell; seeded). NaN where a cell has no such draw."""
    cells = list(itertools.product((False, True), repeat=len(factors)))
    wins = {c: [] for c in cells}
    for ic, mb in pairs:
        kind, winner = verdict(ic, mb)
        if kind == BOTH:
            on = set(ic['cell'].split('+'))
            wins[tuple(f in on for f in factors)].append(winner == 'mbdr')
    if any(not w for w in wins.values()):
        return {t: (math.nan,) * 3 for n in range(1, len(factors) + 1)
                for t in itertools.combinations(factors, n)}
    rng = np.random.default_rng(seed)
    rates = np.array([[np.mean(w)] + [np.mean(rng.choice(w, len(w))) for _ in range(reps)]
                      for w in (np.array(wins[c], float) for c in cells)])       # cells x (1 + reps)
    out = {}
    for n in range(1, len(factors) + 1):
        for term in itertools.combinations(range(len(factors)), n):
            sign = np.array([np.prod([1 if c[j] else -1 for j in term]) for c in cells], float)
            effect = 100 * sign @ rates / (len(cells) / 2)
            lo, hi = np.percentile(effect[1:], [2.5, 97.5])
            out[tuple(factors[j] for j in term)] = (float(effect[0]), float(lo), float(hi))
    return out


def _factorial(pairs: list) -> list[str]:
    """A factorial study's answer to "when": each cell's verdicts per regime, and the factors' effects."""
    if not pairs or 'cell' not in pairs[0][0]:
        return []
    cells = list(dict.fromkeys(ic['cell'] for ic, _ in pairs))      # in the design's order
    factors = cells[-1].split('+')                                   # the last has every factor on
    lines = ['', '## When: each condition on and off (a factorial design)', '',
             'Every combination of the conditions, each on (its level drawn from its range) or off (no loss, '
             'no disturbance, the model equal to the real servo), the same number of draws each. The '
             'saturated regime (the battery\'s saturation kept and a disturbance larger than the wheels can '
             'reject at full voltage) apart from the linear one.', '',
             *_class_header('regime: conditions on')]
    for regime in ('linear', 'saturated'):
        for cell in cells:
            sel = [verdict(ic, mb) for ic, mb in pairs if ic['cell'] == cell and ic['regime'] == regime]
            if sel:
                lines.append(_class_row(f'{regime}: {cell.replace("+", " + ").replace("_", " ")}', sel))
    linear = [(ic, mb) for ic, mb in pairs if ic['regime'] == 'linear']
    effects = factorial_effects(linear, factors)
    lines += ['', 'The effects of the conditions on MBDR\'s like-for-like win rate in the linear regime '
                  '(percentage points, 95 % bootstrap intervals): a main effect is the mean rate with the '
                  'condition on minus with it off; an interaction, how much the effect of one condition '
                  'depends on the others.', '', '| effect | percentage points |', '|---|---|']
    for term, (e, lo, hi) in effects.items():
        name = ' × '.join(t.replace('_', ' ') for t in term)
        lines.append(f"| {name} | {_cell(e, '+.0f', '')} ({_cell(lo, '+.0f', '')} to "
                     f"{_cell(hi, '+.0f', '')}) |")
    every = ' × '.join(t.replace('_', ' ') for t in factors)
    e, lo, hi = effects[tuple(factors)]
    if math.isfinite(e):
        shows = 'excludes' if lo > 0 or hi < 0 else 'includes'
        lines += ['', f'The interaction of all the conditions ({every}) is {e:+.0f} points, its interval '
                      f'{shows} 0: ' + ('MBDR\'s advantage depends on their being present together.'
                                        if shows == 'excludes' else
                                        'the draws do not show that MBDR\'s advantage needs them together; '
                                        'read the main effects for what each condition does alone.')]
    return lines


def _goal_failures(pairs: list) -> list[str]:
    """The headline, over the draws where both reach the goal, and how far the failed runs got."""
    judged = [(verdict(ic, mb), ic, mb) for ic, mb in pairs]
    both = [w for (k, w), _, _ in judged if k == BOTH]
    share, lo, hi = win_rate(sum(w == 'mbdr' for w in both), len(both))
    lines = ['']
    if both:
        lines.append(f'Where both reach the goal ({len(both)} draws), MBDR tracks better in '
                     f'{100 * share:.0f} % of them (95 % interval {100 * lo:.0f}–{100 * hi:.0f} %).')
    neither = [(ic, mb) for (k, _), ic, mb in judged if k == NEITHER]
    missed = {'ic': sum(1 for ic, _ in pairs if ic['goal_reached'] is not True),
              'mbdr': sum(1 for _, mb in pairs if mb['goal_reached'] is not True)}
    lines.append(f'The goal is missed by IC in {missed["ic"]} and by MBDR in {missed["mbdr"]} of '
                 f'{len(pairs)} draws.')
    if neither:
        progress = {s: _median([pair[j]['path_progress'] for pair in neither])
                    for j, s in enumerate(('ic', 'mbdr'))}
        lines[-1] += (f' Where both miss it ({len(neither)}), IC gets {100 * progress["ic"]:.0f} % of the '
                      f'way along the path and MBDR {100 * progress["mbdr"]:.0f} % (medians).')
    return lines


def _where_ic_wins(pairs: list) -> list[str]:
    """What the draws IC wins (like for like) have in common."""
    lines: list[str] = []
    fails = [(ic, mb) for ic, mb in pairs if verdict(ic, mb)[1] == 'ic']
    if fails:
        unstable_mb = sum(1 for ic, mb in fails if mb['stable'] is not True)
        unstable_ic = sum(1 for ic, mb in fails if ic['stable'] is not True)
        saturated = sum(1 for ic, mb in fails if (mb['time_saturated_s'] or 0) > (ic['time_saturated_s'] or 0)
                        + 1.0)
        lines += ['', f'Where IC wins ({len(fails)} draws): MBDR\'s loop unstable in '
                      f'{unstable_mb}, IC\'s in {unstable_ic}; MBDR saturated longer (by > 1 s) in '
                      f'{saturated}; '
                      f'median N {np.median([ic["N"] for ic, _ in fails]):.0f} against '
                      f'{np.median([ic["N"] for ic, _ in pairs]):.0f} over all draws.']
    return lines


def _map_cell(ic: dict, mb: dict) -> str:
    """A draw on the map in a few words: both loops' sensitivity peaks (dB; † unstable, ✓ within the QFT
    stability margin), then the H path's like-for-like winner and how much better it tracks, or who fails."""
    loops = ' / '.join(f'{r["sensitivity_peak_dB"]:.0f}' + ('†' if r['stable'] is not True else
                                                           '✓' if r['qft_margin_ok'] is True else '')
                       for r in (ic, mb))
    kind, winner = verdict(ic, mb)
    if kind == BOTH:
        r = _ratio(ic, mb)
        path = f'MBDR {r:.2f}×' if winner == 'mbdr' else f'IC {1 / r:.2f}×' if winner == 'ic' else 'equal'
    else:
        path = {IC_FAILED: 'IC fails', MBDR_FAILED: 'MBDR fails', NEITHER: 'both fail'}[kind]
    return f'{loops} dB; {path}'


def _unmodelled(rows: Sequence[dict[str, Any]]) -> list[str]:
    """What the real servo's extra pole and delay do to both loops and to the H path, per N: a table of
    delay against the extra pole, where the verdict flips towards IC, and where the paper's examples sit."""
    if not varies_unmodelled(rows):
        return []
    pairs = paired(rows)
    mu = QFT_SPEC.mu
    lines = ['', '## Unmodelled dynamics: what the model lacks', '',
             'The real servos get what the first-order model lacks: a transport delay of 0…k fast periods '
             'and an extra pole in front of eq. 12 (its time constant over τ); the model is the rest of the '
             'servo, exact. Each cell: the sensitivity peak of IC\'s loop and of MBDR\'s on the real plant '
             f'(dB; ✓: within the QFT stability margin |1 + L| ≥ μ = {mu:g}, a peak ≤ '
             f'{20 * math.log10(1 / mu):.1f} '
             'dB; †: unstable, spectral radius ≥ 1), then the H path\'s like-for-like winner and how many '
             'times smaller its cross-track error RMS is, or who fails the goal. Map: `unmodelled.png`.']
    for N in sorted({ic['N'] for ic, _ in pairs}):
        sel = [(ic, mb) for ic, mb in pairs if ic['N'] == N]
        lags = sorted({ic['lag_ratio'] for ic, _ in sel})
        lines += ['', f'N = {N} (IC / MBDR):', '',
                  '| delay \\ extra pole / τ | ' + ' | '.join(f'{g:g}' for g in lags) + ' |',
                  '|---|' + '---|' * len(lags)]
        for delay in sorted({ic['delay'] for ic, _ in sel}):
            cells = ['; '.join(_map_cell(ic, mb) for ic, mb in sel if ic['delay'] == delay
                               and ic['lag_ratio'] == g) or '–' for g in lags]
            lines.append(f'| {delay} | ' + ' | '.join(cells) + ' |')
    ratios = [_ratio(ic, mb) for ic, mb in pairs if verdict(ic, mb)[0] == BOTH]
    lines += ['', _flip(pairs), '', _fast_unstable(rows), '',
              'On the H path the verdicts barely move: where both reach the goal, IC\'s cross-track error '
              f'is {min(ratios):.2f}–{max(ratios):.2f}× MBDR\'s ({len(ratios)} of {len(pairs)} draws).'
              if ratios else 'No draw has both loops reaching the goal.']
    examples = example_coordinates()
    (d1, g1), (d2, g2) = examples['example1'], examples['example2']
    lines += ['', 'The paper\'s examples on this map (from their loop files): Example 1 at delay '
                  f'{d1}, extra pole {g1:g} (its real plant differs by a slow pole–zero pair, (10 s + 1)/'
                  '(100 s + 1): model error, not dynamics the model lacks), where the paper finds MBDR best; '
                  f'Example 2 at delay {d2}, extra pole {g2:g} (0.13/(z³(z − 0.92)) against 0.15/(z − 0.9)), '
                  'where the paper finds IC best and MBDR outside the QFT margin (Figs. 17, 19, 20). '
                  + _at(pairs, d2, g2)]
    return lines


def _ic_alone_holds(pairs: list) -> bool:
    """Whether in every draw IC's loop keeps the QFT stability margin and MBDR's does not."""
    return bool(pairs) and all(ic['qft_margin_ok'] is True and mb['qft_margin_ok'] is not True
                               for ic, mb in pairs)


def _flip(pairs: list) -> str:
    """Per N and extra pole, the smallest delay from which on (there and at every larger delay of the map)
    IC's loop keeps the QFT stability margin and MBDR's does not: the paper's Example 2 verdict."""
    parts = []
    delays = sorted({ic['delay'] for ic, _ in pairs})
    for N in sorted({ic['N'] for ic, _ in pairs}):
        for g in sorted({ic['lag_ratio'] for ic, _ in pairs}):
            here = [(ic, mb) for ic, mb in pairs if ic['N'] == N and ic['lag_ratio'] == g]
            flip = next((d for d in delays
                         if _ic_alone_holds([(ic, mb) for ic, mb in here if ic['delay'] >= d])), None)
            parts.append(f'N = {N}, extra pole {g:g} τ: ' + (f'from a delay of {flip} on' if flip is not None
                                                              else 'nowhere'))
    return ('Where the verdict flips towards IC (IC\'s loop within the QFT stability margin and MBDR\'s '
            'not, from that delay to the largest of the map): ' + '; '.join(parts) + '.')


def _fast_unstable(rows: Sequence[dict[str, Any]]) -> str:
    """Per extra pole, the smallest delay at which the single-rate loop (the reference at N = 1) is
    unstable."""
    fast = [r for r in rows if not r['question'] and r['strategy'] == 'fast']
    parts = []
    for g in sorted({r['lag_ratio'] for r in fast}):
        unstable = sorted({r['delay'] for r in fast if r['lag_ratio'] == g and r['stable'] is not True})
        parts.append(f'from a delay of {unstable[0]} periods with an extra pole of {g:g} τ' if unstable else
                     f'at no delay with an extra pole of {g:g} τ')
    return ('The single-rate loop at N = 1 (the yardstick) is unstable ' + '; '.join(parts) + '.') if fast \
        else ''


def _at(pairs: list, delay: int, lag: float) -> str:
    """The study's loops at Example 2's point of the map."""
    here = [(ic, mb) for ic, mb in pairs if ic['delay'] == delay and math.isclose(ic['lag_ratio'], lag)]
    if not here:
        return 'The study has no draw at that point.'
    each = '; '.join(f"N = {ic['N']}: {_map_cell(ic, mb)}" for ic, mb in here)
    return f'There the study finds (IC / MBDR): {each}.'


def _watchdog_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """How often the stale-sample rule (a loop stops at 0 V when its newest sample is older than its maximum
    age) acted, per N: where it acts, a draw measures the rule as much as the strategy."""
    runs = [r for r in rows if r['strategy'] in ('ic', 'mbdr')
            and not math.isnan(r.get('watchdog_stopped_share', math.nan))]      # a run, not a refused loop
    if not runs:
        return []
    lines = ['', '## The stale-sample rule, per N (IC and MBDR runs; maximum sample age the larger of '
                 f'{MAX_SAMPLE_AGE:g} s and {LOST_IN_A_ROW + 1} N T)',
             '', '| N | runs | runs it stopped | median share of wheel-periods stopped | largest share |',
             '|---|---|---|---|---|']
    for n in sorted({r['N'] for r in runs}):
        sel = [r for r in runs if r['N'] == n]
        shares = [r['watchdog_stopped_share'] for r in sel]
        stopped = sum(r['watchdog_stops'] > 0 for r in sel)
        lines.append(f"| {n} | {len(sel)} | {stopped} | {_cell(100 * _median(shares), '.1f', ' %')} | "
                     f"{_cell(100 * max(shares), '.1f', ' %')} |")
    return lines


def _energy_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Median energy saved and tracking, against the same draw's fast loop at N = 1."""
    lines: list[str] = []
    saved = energy_saved(rows)
    if saved:
        lines += ['', '## Energy against tracking (vs the same draw\'s fast loop at N = 1, medians)', '',
                  '| strategy | sensor energy saved | total energy saved | cross-track error |',
                  '|---|---|---|---|']
        for s in sorted({r['strategy'] for r in saved}):
            sel = [r for r in saved if r['strategy'] == s]
            sensor, total, xte = (_median([r[k] for r in sel]) for k in ('sensor_saved', 'total_saved',
                                                                            'xte_ratio'))
            lines.append(f"| {s} | {_cell(100 * sensor, '.0f', ' %')} | {_cell(100 * total, '.0f', ' %')} | "
                         f"{_cell(xte, '.2f', '×')} |")
    return lines


def _question1(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Question (1): the paper's d(t) = 2 sin(0.2 t), N = 3, with and without saturation."""
    lines: list[str] = []
    lines += ['', '## (1) The paper\'s d(t) = 2 sin(0.2 t), N = 3, with and without saturation', '',
              '| saturation | strategy | goal | xte RMS (m) | time saturated (s) |', '|---|---|---|---|---|']
    for r in sorted((r for r in rows if r['question'] == 'q1'), key=lambda r: (not r['saturation'],
                                                                               r['strategy'])):
        lines.append(f"| {'kept' if r['saturation'] else 'lifted'} | {r['strategy']} | "
                     f"{'yes' if r['goal_reached'] else 'no'} | {r['xte_rms_m']:.4g} | "
                     f"{r['time_saturated_s']:.1f} |")
    q1 = {(r['saturation'], r['strategy']): r for r in rows if r['question'] == 'q1'}
    if (False, 'ic') in q1 and (False, 'mbdr') in q1:
        ic, mb = q1[(False, 'ic')], q1[(False, 'mbdr')]
        ratio = _ratio(ic, mb)
        verdict = 'MBDR rejects the disturbance and IC does not, as the paper says (Fig. 23).' if ratio > 2 \
            else 'the paper\'s rejection claim does not show on the H path here.'
        times = f'is {ratio:.2g}×' if math.isfinite(ratio) else 'has no ratio to (one of them is 0) that of'
        lines += ['', f'In the linear regime IC\'s cross-track error {times} MBDR\'s '
                      f'({ic["xte_rms_m"]:.3g} m against {mb["xte_rms_m"]:.3g} m): {verdict}']
    return lines


def _question2(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Question (2): the sensor share that a 27 % power cut from N = 1 to 3 implies."""
    lines: list[str] = []
    lines += ['', '## (2) "27 % less power from N = 1 to 3"', '']
    q2 = {(r['N'], r['strategy']): r for r in rows if r['question'] == 'q2'}
    for s in ('mbdr', 'ic'):
        if (1, s) not in q2 or (3, s) not in q2:
            continue
        m1, m3 = q2[(1, s)]['motor_energy_J'], q2[(3, s)]['motor_energy_J']
        s1, s3 = q2[(1, s)]['sensor_energy_J'], q2[(3, s)]['sensor_energy_J']
        # the robot's sensor c times ours: 1 - (m3 + c s3) / (m1 + c s1) = cut
        cut = PAPER_POWER_CUT
        denominator = (1 - cut) * s1 - s3
        c = (m3 - (1 - cut) * m1) / denominator if denominator > 0 else math.nan
        if c > 0:
            share = c * s1 / (m1 + c * s1)
            lines.append(f'- {s.upper()}: motor {m1:.0f} J at N = 1, {m3:.0f} J at N = 3; our sensor '
                         f'{s1:.3g} J → {s3:.3g} J. A 27 % cut needs the position sensor to draw '
                         f'{100 * share:.0f} % of the robot\'s energy at N = 1 ({c:.0f}× the HC-SR04 figures '
                         'assumed).')
        else:
            lines.append(f'- {s.upper()}: motor {m1:.0f} J at N = 1, {m3:.0f} J at N = 3: the motors alone '
                         'grow by more than any sensor share can save; no share gives a 27 % cut.')
    return lines

"""Reproduction of the paper's analysis (Figs. 10-20 and 22) and a claim-by-claim report.

:func:`reproduce` reads the loop files of the examples (installed in ``share/dr_ugv_control/loops``),
simulates and analyses the three strategies, writes the PNG figures and ``report.md`` into ``out`` and returns
the claims. Every number in the report is computed here; nothing is copied from the paper.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dr_ugv_base.share import share
from dr_ugv_control.drfreq import loop_freqresp
from dr_ugv_control.lifting import spectral_radius
from dr_ugv_control.loopfile import load_loop
from dr_ugv_control.loops import ANALYSIS_STRATEGIES, loop_parts, periodic_loop
from dr_ugv_control.plots import (
    NicholsCurve,
    NicholsPanel,
    plot_dr_bode,
    plot_nichols_qft,
    plot_time_responses,
)
from dr_ugv_control.qft import Spec, StrategyQFT, analyze_strategy, gain_scan, margins_from_mu, open_loop
from dr_ugv_control.simulate import simulate
from dr_ugv_control.synthesis import Design, design

__all__ = ['Claim', 'EXAMPLES', 'default_loops_dir', 'nichols_panel', 'reproduce']

# Analysis frequencies (rad/s) of the QFT bounds for each example, up to the fast Nyquist π/T.
QFT_OMEGA = {'example1': [0.04, 0.1, 0.3, 1.0, 2.0, 5.0, 10.0, 20.0],
             'example2': [0.01, 0.05, 0.1, 0.3, 1.0, 1.7, 2.0, 3.0],
             'ugv': [0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0]}
EXAMPLES = {'example1': ('example1.yaml', 'example1_real.yaml', 0.3),
            'example2': ('example2.yaml', 'example2_real.yaml', 0.3),
            'ugv': ('ugv.yaml', 'ugv_mismatch.yaml', 0.6)}
GAINS = np.unique(np.r_[np.logspace(-2, 3, 201), 1.0, 1.3, 300.0])
SETTLE_BAND = 0.05   # settling: |y - r| <= 5 % of the step for the rest of the run


@dataclass(frozen=True)
class Claim:
    where: str
    paper: str
    found: str
    verdict: str    # 'agrees', 'disagrees' or 'partly'


def default_loops_dir() -> Path:
    """The installed loop files of the examples: share/dr_ugv_control/loops."""
    return share('dr_ugv_control') / 'loops'


def _rho(d: Design, strategy: str, plant: str = 'real', gain: float = 1.0) -> float:
    return spectral_radius(periodic_loop(loop_parts(d, plant, gain), strategy))


def _settling(t: np.ndarray, y: np.ndarray, r: float = 1.0) -> float:
    bad = np.nonzero(np.abs(y - r) > SETTLE_BAND * abs(r))[0]
    if bad.size == 0:
        return 0.0
    return float('inf') if bad[-1] == t.size - 1 else float(t[bad[-1] + 1])


def _steps(d: Design, K: int, dist=None, ylim=None, path=None, title=''):
    t = np.arange(K) * d.T
    dd = np.zeros(K) if dist is None else dist(t)
    res = {s: simulate(d, s, K, r=1.0, d=dd) for s in ANALYSIS_STRATEGIES}
    if path is not None:
        plot_time_responses(list(res.values()), path, title=title, ylim=ylim)
    return res


def _list(values: np.ndarray) -> str:
    return ', '.join(f'{w:g}' for w in values) or 'none'


def _fmt_s(x: float) -> str:
    return 'never' if np.isinf(x) else f'{x:.1f} s'


def _bode(d: Design, path: Path, title: str) -> dict:
    omega = np.logspace(-3, np.log10(np.pi / d.T), 500)
    resp = {s: {inp: loop_freqresp(loop_parts(d, 'real'), s, inp, omega)
                for inp in ('reference', 'disturbance')} for s in ANALYSIS_STRATEGIES}
    plot_dr_bode(resp, path, d.T, d.N, title)
    return resp


def _bandwidth(fr) -> float:
    """First ω (rad/s) where |Y/R| falls 3 dB below its value at the lowest frequency."""
    mag = np.abs(fr.fundamental)
    below = np.nonzero(mag < mag[0] / np.sqrt(2))[0]
    return float(fr.omega[below[0]]) if below.size else float('inf')


def nichols_panel(d: Design, strategy: str, omega_qft: np.ndarray, title: str,
                   extra_gain: float | None = None) -> NicholsPanel:
    dense = np.unique(np.r_[np.logspace(-3, np.log10(np.pi / d.T), 700), omega_qft])
    marks = np.searchsorted(dense, omega_qft)
    curves = [NicholsCurve('nominal (plant = model)', open_loop(d, strategy, 'model', dense), marks, ':',
                           '0.3'),
              NicholsCurve(f'real plant (ρ = {_rho(d, strategy):.4f})', open_loop(d, strategy, 'real', dense),
                           marks, '-', 'tab:red')]
    if extra_gain is not None:
        rho = _rho(d, strategy, gain=extra_gain)
        curves.append(NicholsCurve(f'real plant, gain × {extra_gain:g} (ρ = {rho:.4f})',
                                   open_loop(d, strategy, 'real', dense, extra_gain), marks, '--',
                                   'tab:purple'))
    return NicholsPanel(title, curves)


def _qft_table(results: dict[str, StrategyQFT], spec: Spec) -> list[str]:
    omega = next(iter(results.values())).omega
    head = '| strategy | ρ (real) | ' + ' | '.join(f'ω = {w:g}' for w in omega) + ' |'
    lines = [head, '|' + '---|' * (len(omega) + 2)]
    for s, r in results.items():
        cells = []
        for j in range(omega.size):
            mark = ('M' if r.margin_ok[j] else '·') + ('D' if r.disturbance_ok[j] else '·')
            cells.append(f'{mark} {abs(1 + r.L_real[j]):.3g}')
        verdict = '' if r.rho_real < 1 else ' unstable'
        lines.append(f'| {s} | {r.rho_real:.4f}{verdict} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    lines.append(f'Cells: M = |1+L| ≥ μ = {spec.mu:g}, D = |1+L| ≥ 1/δ(ω) = {spec.delta_w0:g}/ω, then |1+L| '
                 'with the real plant (L = 1/S - 1 from the DR sensitivity). For an unstable loop the bounds '
                 'are meaningless (no steady state); its row is shown only for completeness.')
    return lines


def _scan_text(d: Design, strategy: str, spec: Spec, omega: np.ndarray) -> tuple[str, object]:
    scan = gain_scan(d, strategy, spec, omega, GAINS)
    stable = scan.gains[scan.rho < 1]
    stab = (f'stable for gains {stable.min():.3g} … {stable.max():.3g}' if stable.size
            else 'unstable for every gain')
    ranges = scan.ranges()
    feas = ', '.join(f'[{a:.3g}, {b:.3g}]' for a, b in ranges) if ranges else 'none'
    return f'{strategy}: {stab} (of {GAINS.min():g} … {GAINS.max():g}); both specs and stable: {feas}', scan


def reproduce(out: str | Path, loops_dir: str | Path | None = None) -> list[Claim]:
    """Write the figures and ``report.md`` into ``out``; return the claims."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    loops = Path(loops_dir) if loops_dir else default_loops_dir()
    D = {name: (design(load_loop(loops / nom)), design(load_loop(loops / real)))
         for name, (nom, real, _) in EXAMPLES.items()}
    d2b = design(load_loop(loops / 'example2_real_b.yaml'))
    claims: list[Claim] = []
    qft: dict[str, tuple] = {}          # per loop: its real design, QFT results, spec and frequencies
    _example1(*D['example1'], out, claims, qft)
    rho2b = _example2(*D['example2'], d2b, out, claims, qft)
    _ugv(D['ugv'][1], out, claims, qft)
    _write_report(out, claims, D, qft, rho2b)
    return claims


def _example1(n1, r1, out: Path, claims: list[Claim], qft: dict) -> None:
    """Example 1 (Figs. 10-15): its claims and figures."""
    s10 = _steps(n1, 200, path=out / 'fig10_ex1_step_model.png', title='Fig. 10: Example 1, no mismatch')
    s11 = _steps(r1, 600, path=out / 'fig11_ex1_step_real.png', title='Fig. 11: Example 1, with mismatch')
    gap = np.abs(s10['fast'].y - s10['ic'].y).max()
    gap_m = np.abs(s10['fast'].y - s10['mbdr'].y).max()
    claims.append(Claim('Ex. 1, Fig. 10', 'without mismatch fast and IC have the same response',
                        f'max |y_fast - y_IC| = {gap:.2e}; MBDR differs from fast by at most {gap_m:.3f}',
                        'agrees' if gap < 1e-9 else 'disagrees'))
    ts = {s: _settling(r.t, r.y) for s, r in s11.items()}
    claims.append(Claim('Ex. 1, Fig. 11', 'with mismatch IC is very slow, MBDR similar to fast',
                        '5 % settling: ' + ', '.join(f'{s} {_fmt_s(v)}' for s, v in ts.items()) + '; ρ: '
                        + ', '.join(f'{s} {_rho(r1, s):.4f}' for s in ANALYSIS_STRATEGIES),
                        'agrees' if ts['ic'] > 3 * max(ts['fast'], ts['mbdr']) else 'disagrees'))
    bode1 = _bode(r1, out / 'fig12_ex1_bode.png', 'Figs. 12: Example 1 with mismatch, Y/R and Y/D')
    bw = {s: _bandwidth(bode1[s]['reference']) for s in ANALYSIS_STRATEGIES}
    claims.append(Claim('Ex. 1, Fig. 12', 'the IC closed loop has a small bandwidth',
                        '-3 dB bandwidth of Y/R: ' + ', '.join(f'{s} {v:.3g} rad/s' for s, v in bw.items()),
                        'agrees' if bw['ic'] < 0.5 * min(bw['fast'], bw['mbdr']) else 'disagrees'))
    spec1 = Spec(0.3, 1.5)
    w1 = np.array(QFT_OMEGA['example1'])
    q1 = {s: analyze_strategy(r1, s, spec1, w1) for s in ANALYSIS_STRATEGIES}
    txt_m, scan_m = _scan_text(r1, 'mbdr', spec1, w1)
    txt_i, scan_i = _scan_text(r1, 'ic', spec1, w1)
    g_m = scan_m.ranges()[0][0] if scan_m.ranges() else None
    plot_nichols_qft([nichols_panel(r1, 'mbdr', w1, 'MBDR', g_m)], spec1, w1, out / 'fig13_ex1_mbdr_qft.png',
                     'Fig. 13: Example 1, MBDR, μ = 0.3, δ(ω) = ω/1.5')
    plot_nichols_qft([nichols_panel(r1, 'ic', w1, 'IC', 300.0)], spec1, w1, out / 'fig14_ex1_ic_qft.png',
                     'Fig. 14: Example 1, IC, μ = 0.3, δ(ω) = ω/1.5')
    claims.append(Claim('Ex. 1, Fig. 13', 'a small gain increase makes MBDR meet both specifications', txt_m,
                        'agrees' if g_m is not None and g_m <= 2 else ('partly' if g_m else 'disagrees')))
    rho300 = _rho(r1, 'ic', gain=300.0)
    claims.append(Claim('Ex. 1, Fig. 14', 'no IC gain meets the low-frequency disturbance spec; ×300 is '
                                          'unstable',
                        f'{txt_i}; ρ at gain 300 = {rho300:.4f}',
                        'agrees' if not scan_i.ranges() and rho300 >= 1 else 'disagrees'))
    sin04 = lambda t: np.sin(0.04 * t)  # noqa: E731
    s15 = _steps(r1, 4000, dist=sin04, path=out / 'fig15_ex1_disturbance.png',
                 title='Fig. 15: Example 1 with mismatch, step and d(t) = sin(0.04 t)')
    tail = slice(-1571, None)   # the last ~157 s, one period of the disturbance
    resid = {s: np.abs(r.y[tail] - 1.0).max() for s, r in s15.items()}
    sg = {s: abs(loop_freqresp(loop_parts(r1, 'real'), s, 'disturbance', [0.04]).fundamental[0])
          for s in ANALYSIS_STRATEGIES}
    claims.append(Claim('Ex. 1, Fig. 15', 'IC does not reject d(t) = sin(0.04 t); MBDR does',
                        'max |y - r| over the last period: '
                        + ', '.join(f'{s} {v:.3f}' for s, v in resid.items())
                        + '; |Y/D(0.04)|: ' + ', '.join(f'{s} {v:.3f}' for s, v in sg.items()),
                        'agrees' if resid['ic'] > 3 * resid['mbdr'] else 'disagrees'))

    qft['example1'] = (r1, q1, spec1, w1)


def _example2(n2, r2, d2b, out: Path, claims: list[Claim], qft: dict) -> dict[str, float]:
    """Example 2 (Figs. 16-20; the plant 0.4/(z^3(z-0.96))): its claims and figures; that plant's radii."""
    s16 = _steps(n2, 60, path=out / 'fig16_ex2_step_model.png', title='Fig. 16: Example 2, no mismatch')
    spread = max(np.abs(s16[a].y - s16[b].y).max() for a in ANALYSIS_STRATEGIES for b in ANALYSIS_STRATEGIES)
    claims.append(Claim('Ex. 2, Fig. 16', 'without mismatch the three loops respond very similarly',
                        f'largest difference between any two outputs: {spread:.3f} (step of 1)',
                        'agrees' if spread < 0.25 else 'partly'))
    s17 = _steps(r2, 80, ylim=(-1, 3), path=out / 'fig17_ex2_step_real.png',
                 title='Fig. 17: Example 2, real plant 0.13/(z^3 (z - 0.92))')
    rho2 = {s: _rho(r2, s) for s in ANALYSIS_STRATEGIES}
    iae2 = {s: float(np.sum(np.abs(r.y - 1.0))) for s, r in s17.items()}
    best = min(('ic', 'mbdr'), key=iae2.get)
    claims.append(Claim('Ex. 2, Fig. 17', 'with 0.13/(z^3(z-0.92)) fast is unstable and IC is best',
                        'ρ: ' + ', '.join(f'{s} {v:.4f}' for s, v in rho2.items()) + '; IAE over 80 s: '
                        + ', '.join(f'{s} {v:.3g}' for s, v in iae2.items()),
                        'agrees' if rho2['fast'] >= 1 and best == 'ic' else
                        ('partly' if rho2['fast'] >= 1 else 'disagrees')))
    _bode(r2, out / 'fig18_ex2_bode.png', 'Fig. 18: Example 2 with mismatch, Y/R and Y/D')
    spec2 = Spec(0.3, 1.5)
    w2 = np.array(QFT_OMEGA['example2'])
    q2 = {s: analyze_strategy(r2, s, spec2, w2) for s in ANALYSIS_STRATEGIES}
    plot_nichols_qft([nichols_panel(r2, 'ic', w2, 'IC')], spec2, w2, out / 'fig19_ex2_ic_qft.png',
                     'Fig. 19: Example 2, IC, μ = 0.3, δ(ω) = ω/1.5')
    plot_nichols_qft([nichols_panel(r2, 'mbdr', w2, 'MBDR', 1.3)], spec2, w2, out / 'fig20_ex2_mbdr_qft.png',
                     'Fig. 20: Example 2, MBDR, μ = 0.3, δ(ω) = ω/1.5')
    ic_all = bool(q2['ic'].margin_ok.all() and q2['ic'].disturbance_ok.all())
    claims.append(Claim('Ex. 2, Fig. 19', 'IC meets μ = 0.3 and δ(ω) = ω/1.5',
                        f'IC meets the margin at {int(q2["ic"].margin_ok.sum())}/{w2.size} and the '
                        f'disturbance spec at {int(q2["ic"].disturbance_ok.sum())}/{w2.size} QFT frequencies '
                        f'(fails at ω = {_list(w2[~q2["ic"].disturbance_ok])})',
                        'agrees' if ic_all else 'partly'))
    rho13 = _rho(r2, 'mbdr', gain=1.3)
    q13 = analyze_strategy(r2, 'mbdr', spec2, w2, gain=1.3)
    m_all = bool(q2['mbdr'].margin_ok.all() and q2['mbdr'].disturbance_ok.all())
    claims.append(Claim('Ex. 2, Fig. 20', 'MBDR fails both specs; gain 1.3 meets the disturbance spec but is '
                                          'unstable',
                        f'gain 1: meets all = {m_all}, fails disturbance at ω = '
                        f'{_list(w2[~q2["mbdr"].disturbance_ok])}; gain 1.3: '
                        f'disturbance spec met at {int(q13.disturbance_ok.sum())}/{w2.size}, ρ = {rho13:.4f}',
                        'agrees' if (not m_all and rho13 >= 1) else 'partly'))
    rho2b = {s: _rho(d2b, s) for s in ANALYSIS_STRATEGIES}
    _steps(d2b, 60, ylim=(-1, 3), path=out / 'fig17b_ex2_step_real_b.png',
           title='Example 2, real plant 0.4/(z^3 (z - 0.96))')
    stable_b = gain_scan(d2b, 'mbdr', spec2, w2, GAINS)
    gmax = stable_b.gains[stable_b.rho < 1].max() if (stable_b.rho < 1).any() else None
    claims.append(Claim('Ex. 2, 0.4/(z^3(z-0.96))', 'IC is unstable and MBDR gives an acceptable response',
                        'ρ: ' + ', '.join(f'{s} {v:.4f}' for s, v in rho2b.items())
                        + (f'; MBDR is stable only with G1 scaled by ≤ {gmax:.3g}' if gmax else ''),
                        'agrees' if rho2b['ic'] >= 1 and rho2b['mbdr'] < 1 else
                        ('partly' if rho2b['ic'] >= 1 else 'disagrees')))

    qft['example2'] = (r2, q2, spec2, w2)
    return rho2b


def _ugv(ru, out: Path, claims: list[Claim], qft: dict) -> None:
    """The UGV wheel loop (Fig. 22): its claim and figures."""
    spec3 = Spec(0.6, 1.5)
    w3 = np.array(QFT_OMEGA['ugv'])
    q3 = {s: analyze_strategy(ru, s, spec3, w3) for s in ANALYSIS_STRATEGIES}
    plot_nichols_qft([nichols_panel(ru, 'ic', w3, 'IC'), nichols_panel(ru, 'mbdr', w3, 'MBDR')], spec3, w3,
                     out / 'fig22_ugv_qft.png', 'Fig. 22: UGV, model 0.2/(0.2s+1), μ = 0.6, δ(ω) = ω/1.5')
    dist = {s: int(q3[s].disturbance_ok.sum()) for s in ('ic', 'mbdr')}
    su = _steps(ru, 600, dist=lambda t: 2 * np.sin(0.2 * t), path=out / 'ugv_disturbance.png',
                title='UGV wheel loop with mismatch, step and d(t) = 2 sin(0.2 t)')
    ru_res = {s: np.abs(r.y[-315:] - 1.0).max() for s, r in su.items()}
    claims.append(Claim('UGV, Fig. 22', 'with a strongly wrong model MBDR is much better than IC',
                        f'QFT frequencies meeting the disturbance spec: IC {dist["ic"]}/{w3.size}, MBDR '
                        f'{dist["mbdr"]}/{w3.size}; max |y - r| over the last period of d = 2 sin(0.2 t): '
                        + ', '.join(f'{s} {v:.3f}' for s, v in ru_res.items()),
                        'agrees' if dist['mbdr'] > dist['ic'] and ru_res['mbdr'] < ru_res['ic']
                        else 'disagrees'))

    qft['ugv'] = (ru, q3, spec3, w3)


def _write_report(out: Path, claims: list[Claim], D: dict, qft: dict, rho2b: dict[str, float]) -> None:
    """``report.md``: the claims, every loop's spectral radius, the QFT tables and the gain scans."""
    lines = ['# Paper reproduction: Salt et al., "Multirate control strategies for avoiding sample losses"',
             '', 'Generated by `dr-ugv paper`. Spectral radii ρ are of the lifted closed loop at T0 = N T '
             '(the state map over one metaperiod, all internal states included); ρ < 1 is stable.', '']
    mg = margins_from_mu(0.3)
    lines += ['## Claims', '', '| where | the paper says | this project finds | verdict |',
              '|---|---|---|---|']
    def cell(text: str) -> str:
        return text.replace('|', '\\|')
    lines += [f'| {c.where} | {cell(c.paper)} | {cell(c.found)} | **{c.verdict}** |' for c in claims]
    lines += ['', '## Spectral radius of every closed loop', '',
              '| loop | plant | fast | IC | MBDR |', '|---|---|---|---|---|']
    for name, (dn, dr) in D.items():
        for label, dd, plant in (('model', dn, 'model'), ('real', dr, 'real')):
            radii = ' | '.join(f'{_rho(dd, s, plant):.4f}' for s in ANALYSIS_STRATEGIES)
            lines.append(f'| {name} | {label} | {radii} |')
    radii = ' | '.join(f'{rho2b[s]:.4f}' for s in ANALYSIS_STRATEGIES)
    lines.append(f'| example2 | 0.4/(z^3(z-0.96)) | {radii} |')
    titles = {'example1': 'Example 1 (real plant)', 'example2': 'Example 2 (real plant 0.13/(z^3(z-0.92)))',
              'ugv': 'UGV (model 0.2/(0.2s+1))'}
    for name, (_, q, spec, _) in qft.items():
        title = titles[name]
        lines += ['', f'## QFT: {title}', ''] + _qft_table(q, spec)
    lines += ['', '## Gain scans (real plant)', '']
    for name, (d, _, spec, w) in qft.items():
        for s in ANALYSIS_STRATEGIES:
            lines.append(f'- {name}, {_scan_text(d, s, spec, w)[0]}')
    lines += ['', '## Notes', '',
              f'- Margins from |1+L| ≥ μ: GM = 1/(1-μ), PM = 2·asin(μ/2) (μ = 0.3: GM = {mg.gm:.3f} = '
              f'{mg.gm_db:.2f} dB, PM = {mg.pm_deg:.1f}°). The paper prints PM = 180° + 2·acos(μ/2) = '
              f'{mg.pm_paper_deg:.1f}°, a sign slip for 180° - 2·acos(μ/2) = 2·asin(μ/2).',
              '- L of a dual-rate loop is 1/S - 1 with S the DR frequency response of Y/D at the input '
              'frequency (eq. 5 on the lifted model); for the fast loop it is G_R G_p. A gain k scales G_R '
              '(fast, IC) or G1 (MBDR) and the lifted loop is recomputed; the dashed curves are such loops.',
              '- The margin spec of the gain scan is checked on 400 frequencies in (0, π/T], the disturbance '
              'spec at the QFT frequencies listed in the tables.',
              '- IC with a constant output disturbance d keeps a steady error: the controller integrates a '
              'mix of one real sample and N-1 model samples per metaperiod, so |Y/D(0)| ≈ '
              '(N-1)M(1)/(P(1)+(N-1)M(1)) ≠ 0 (exact for a command constant over the metaperiod); no gain '
              'makes IC meet δ(ω) = ω/1.5 at low frequency. For '
              'the same reason IC keeps a steady error on a step when P(1) ≠ M(1) (Example 2, UGV).',
              '- The MBDR of Example 2 is built here from M^T by the exact ZOH inverse (the paper used "a '
              'simple discrete to continuous procedure" it does not give), so its G1 may differ from the '
              'paper\'s. For a first-order model the model-matching and ripple-free G2 coincide.', '']
    (out / 'report.md').write_text('\n'.join(lines))

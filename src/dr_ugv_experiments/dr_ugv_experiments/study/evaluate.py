"""One point of a study, both views of the paper: the analysis of its wheel loop (sec. 4: spectral radius,
the dual-rate sensitivity peak, the QFT margins of sec. 4.2) and its H-path run by the offline runner.
No ROS."""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from dr_ugv_analysis.geometry import cross_track
from dr_ugv_control.qft import Spec, analyze_strategy
from dr_ugv_control.synthesis import SynthesisError, design
from dr_ugv_experiments.batch import run_batch
from dr_ugv_experiments.scenario import Scenario

__all__ = ['evaluate', 'evaluate_batch', 'QFT_SPEC', 'FIGURES']

# The QFT specifications of sec. 4.2 (Example 2 and the UGV case): |1 + L| >= mu, disturbance rejection
# |S| <= omega / delta_w0 below the frequencies checked.
QFT_SPEC = Spec(mu=0.6, delta_w0=1.5)
FIGURES = ('stable', 'spectral_radius', 'spectral_radius_per_period', 'sensitivity_peak_dB',
           'qft_margin_ok', 'qft_disturbance_ok', 'goal_reached', 'completion_time_s', 'path_progress',
           'xte_rms_m', 'xte_max_m', 'sensor_energy_J', 'motor_energy_J', 'total_energy_J',
           'time_saturated_s', 'watchdog_stops', 'watchdog_stopped_share', 'error')


def evaluate(scenario: Scenario) -> dict[str, Any]:
    """The figures of one point (:data:`FIGURES`); a loop the synthesis refuses has only ``error``."""
    return evaluate_batch([scenario])[0]


def evaluate_batch(scenarios: Sequence[Scenario]) -> list[dict[str, Any]]:
    """:func:`evaluate` of each point, their H-path runs advanced together (dr_ugv_experiments.batch)."""
    rows = [_analysis(s) for s in scenarios]
    ok = [i for i, r in enumerate(rows) if not r['error']]
    for i, run in zip(ok, run_batch([scenarios[i] for i in ok]) if ok else [], strict=True):
        scn = scenarios[i]
        xte, _ = cross_track(run.pose[:, :2], run.pose[:, 2], scn.path.points)
        rows[i].update(goal_reached=bool(run.goal_reached),
                       completion_time_s=float(run.t[-1]) if run.goal_reached else math.nan,
                       path_progress=scn.path.project(run.pose[-1, :2]).s / scn.path.length,
                       xte_rms_m=float(np.sqrt(np.mean(xte ** 2))), xte_max_m=float(xte.max()),
                       sensor_energy_J=float(run.sensor_energy), motor_energy_J=float(run.motor_energy),
                       total_energy_J=float(run.sensor_energy + run.motor_energy),
                       time_saturated_s=float(run.time_saturated))
        rows[i]['watchdog_stops'], rows[i]['watchdog_stopped_share'] = run.watchdog()
    return rows


def _analysis(scenario: Scenario) -> dict[str, Any]:
    """The wheel loop's figures (sec. 4); ``error`` when the synthesis refuses the strategy."""
    out: dict[str, Any] = dict.fromkeys(FIGURES, math.nan)
    out['error'] = ''
    try:
        d = design(scenario.loops['left']).require(scenario.strategy)
    except SynthesisError as exc:
        out.update(stable=False, goal_reached=False, error=exc.message)
        return out
    omega = np.logspace(-2.5, 0, 24) * 0.9 * math.pi / scenario.T
    qft = analyze_strategy(d, scenario.strategy, QFT_SPEC, omega)
    sensitivity = 1.0 / np.abs(1.0 + qft.L_real)
    # rho is the radius over one metaperiod N T: its N-th root is the decay per fast period, comparable
    # across N (a loop that decays as fast per period has a radius falling as the N-th power)
    out.update(spectral_radius=float(qft.rho_real), stable=bool(qft.rho_real < 1),
               spectral_radius_per_period=float(qft.rho_real ** (1 / scenario.N)),
               sensitivity_peak_dB=float(20 * np.log10(sensitivity.max())),
               qft_margin_ok=bool(qft.margin_ok.all()), qft_disturbance_ok=bool(qft.disturbance_ok.all()))
    return out

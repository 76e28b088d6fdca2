"""Reports of several runs side by side: relative changes against a baseline, text tables, JSON, CSV."""
from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, fields
from pathlib import Path

from dr_ugv_analysis.run import RunReport

__all__ = ['compare', 'format_table', 'format_summary', 'report_json', 'write_csv', 'SUMMARY']


_NOT_COMPARED = {'bag', 'strategy', 'N', 'scenario', 'goal_reached', 'outcome', 'complete', 'defects'}


def _numeric_keys() -> list[str]:
    return [f.name for f in fields(RunReport) if f.name not in _NOT_COMPARED]


def compare(reports: Sequence[RunReport], baseline: int = 0) -> list[dict[str, float | None]]:
    """Relative change (x - x_base) / |x_base| of each numeric figure of each run; None when undefined."""
    base = asdict(reports[baseline])
    out = []
    for r in reports:
        rel: dict[str, float | None] = {}
        for k in _numeric_keys():
            x, x0 = getattr(r, k), base[k]
            ok = x is not None and x0 is not None and math.isfinite(x) and math.isfinite(x0) and x0 != 0
            rel[k] = (x - x0) / abs(x0) if ok else None
        out.append(rel)
    return out


def _fmt(x: object) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)) or x == []:
        return '-'
    if isinstance(x, list):
        return '; '.join(map(str, x))
    if isinstance(x, bool):
        return 'yes' if x else 'no'
    if isinstance(x, float):
        return f'{x:.4g}'
    return str(x)


def _run_label(r: RunReport, base: bool) -> str:
    return Path(r.bag).name + (' (base)' if base else '') + ('' if r.complete else ' INCOMPLETE')


def format_table(reports: Sequence[RunReport], baseline: int = 0) -> str:
    """Runs side by side (one column each), figures as rows, with the relative change against the baseline."""
    rel = compare(reports, baseline)
    heads = ['figure'] + [_run_label(r, i == baseline) for i, r in enumerate(reports)]
    rows = [heads]
    for f in fields(RunReport):
        if f.name == 'bag':
            continue
        row = [f.name]
        for i, r in enumerate(reports):
            cell = _fmt(getattr(r, f.name))
            change = rel[i].get(f.name)
            if i != baseline and change is not None:
                cell += f' ({change:+.1%})'
            row.append(cell)
        rows.append(row)
    widths = [max(len(row[j]) for row in rows) for j in range(len(heads))]
    lines = ['  '.join(c.ljust(widths[j]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(row))
             for row in rows]
    lines.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(lines)


SUMMARY = ('strategy', 'N', 'goal_reached', 'completion_time_s', 'xte_rms_m', 'xte_max_m', 'heading_rms_rad',
           'sensor_samples', 'sensor_energy_J', 'motor_energy_J', 'total_energy_J')
# Figures whose relative change to the baseline the summary shows next to them.
SUMMARY_CHANGES = ('xte_rms_m', 'sensor_energy_J', 'total_energy_J')


def format_summary(reports: Sequence[RunReport], baseline: int = 0) -> str:
    """One row per run with the key figures, relative changes against the baseline in brackets."""
    rel = compare(reports, baseline)
    rows = [['run', *SUMMARY]]
    for i, r in enumerate(reports):
        row = [_run_label(r, i == baseline)]
        for k in SUMMARY:
            cell = _fmt(getattr(r, k))
            if k in SUMMARY_CHANGES and i != baseline and rel[i].get(k) is not None:
                cell += f' ({rel[i][k]:+.0%})'
            row.append(cell)
        rows.append(row)
    widths = [max(len(row[j]) for row in rows) for j in range(len(rows[0]))]
    lines = ['  '.join(c.ljust(widths[j]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(row))
             for row in rows]
    lines.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def _plain(x: object) -> object:
    return None if isinstance(x, float) and not math.isfinite(x) else x


def report_json(reports: Sequence[RunReport], baseline: int = 0) -> dict:
    """``{"runs": [{<RunReport fields>, "relative_change": {...}}, ...], "baseline": i}``; NaN -> null."""
    rel = compare(reports, baseline) if reports else []
    runs = []
    for r, rc in zip(reports, rel, strict=True):
        d = {k: _plain(v) for k, v in asdict(r).items()}
        d['relative_change'] = rc
        runs.append(d)
    return {'runs': runs, 'baseline': baseline}


def write_csv(reports: Sequence[RunReport], path: str | os.PathLike[str], baseline: int = 0) -> None:
    """One row per run: every figure, then ``rel_<figure>`` relative changes against the baseline."""
    rel = compare(reports, baseline) if reports else []
    keys = [f.name for f in fields(RunReport)]
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(keys + [f'rel_{k}' for k in _numeric_keys()])
        for r, rc in zip(reports, rel, strict=True):
            w.writerow([_fmt_csv(getattr(r, k)) for k in keys] + [_fmt_csv(rc[k]) for k in _numeric_keys()])


def _fmt_csv(x: object) -> object:
    if isinstance(x, list):
        return '; '.join(map(str, x))
    return '' if x is None or (isinstance(x, float) and math.isnan(x)) else x

"""Every figure the README quotes is the one of the main job's report (docs/results/h_path_report.json, the
report.json of `./scripts/main.sh`): the table row by row, and each number of its findings, computed here
from the report's runs. A figure that moves with the code fails here until the README says the new one."""
import json

import pytest

from conftest import ROOT

README = (ROOT / 'README.md').read_text()
REPORT = json.loads((ROOT / 'docs' / 'results' / 'h_path_report.json').read_text())
RUNS = {r['bag'].rsplit('/', 1)[1]: r for r in REPORT['runs']}
CASES = {'mismatch': 'mismatch only', 'mismatch-disturbance-0.3': '+ d = 0.3 sin(0.2t) rad/s',
         'mismatch-disturbance': '+ d = 2 sin(0.2t) rad/s, the paper\'s'}


def xte(r) -> str:
    m = r['xte_rms_m']
    return f'{m * 1e3:.1f} mm' if m < 0.1 else f'{m:.2f} m'


def cell(r) -> str:
    if not r['goal_reached']:
        return f"{xte(r)}, goal not reached in {r['duration_s']:.0f} s"
    return (f"{xte(r)}, {r['completion_time_s']:.0f} s, {r['sensor_energy_J']:.3g} J / "
            f"{r['total_energy_J']:.0f} J")


@pytest.mark.parametrize('case', CASES)
def test_each_row_of_the_table_is_the_reports(case):
    run = lambda s, N: RUNS[f'{case}_{s}_N{N}']  # noqa: E731
    row = (f"| {CASES[case]} (fast N=1: {cell(run('fast', 1))}) | "
           + ' | '.join(cell(run(s, 3)) for s in ('fast', 'ic', 'mbdr')) + ' |')
    assert row in README


def pct(a: float, b: float) -> str:
    """b against a, as a signed percentage."""
    return f'{100 * (b / a - 1):+.1f} %'.replace('-', '−')


def test_the_findings_quote_the_reports_figures():
    ic, mb = RUNS['mismatch-disturbance-0.3_ic_N3'], RUNS['mismatch-disturbance-0.3_mbdr_N3']
    assert f"cross-track error is {ic['xte_rms_m'] / mb['xte_rms_m']:.1f}× MBDR's" in README
    assert f"needs {ic['completion_time_s']:.0f} s against {mb['completion_time_s']:.0f} s" in README
    assert f"and {ic['total_energy_J'] / mb['total_energy_J']:.2f}× the energy" in README
    paper = [s for s in ('fast', 'ic', 'mbdr') if RUNS[f'mismatch-disturbance_{s}_N3']['goal_reached']]
    assert paper == ['ic'] and 'only IC at N = 3 reaches\n  the goal' in README
    one, three = RUNS['mismatch_mbdr_N1'], RUNS['mismatch_mbdr_N3']
    cut = 100 * (1 - three['sensor_energy_J'] / one['sensor_energy_J'])
    assert f'cuts its energy by {cut:.0f} % (MBDR)' in README
    totals = {s: pct(RUNS[f'mismatch_{s}_N1']['total_energy_J'], RUNS[f'mismatch_{s}_N3']['total_energy_J'])
              for s in ('mbdr', 'fast', 'ic')}
    assert (f"the total changes by {totals['mbdr']} for\n  MBDR, {totals['fast']} for fast and "
            f"{totals['ic']} for IC") in README


def test_the_report_is_complete_and_the_main_jobs():
    """18 runs, each bag verified complete, of the installed default scenario's grid."""
    assert len(RUNS) == 18 and all(r['complete'] for r in RUNS.values())
    assert {r['scenario'] for r in RUNS.values()} == {'h_path'}


@pytest.mark.parametrize('table, report, name', [('study.parquet', 'study_report.md', 'paper_claim'),
                                                  ('unmodelled.parquet', 'unmodelled_report.md',
                                                   'unmodelled')])
def test_each_study_report_of_the_guide_is_made_from_its_table(tmp_path, table, report, name):
    """docs/results' study reports (the default study's, the unmodelled-dynamics study's) are what
    write_report makes of their tables, to the byte."""
    import pyarrow.parquet as pq

    from dr_ugv_experiments.study.outputs import write_report
    results = ROOT / 'docs' / 'results'
    rows = pq.read_table(results / table).to_pylist()
    assert write_report(rows, tmp_path, name).read_text() == (results / report).read_text()


def test_the_guide_quotes_lines_of_the_study_reports():
    results = ROOT / 'docs' / 'results'
    lines = {line for report in ('study_report.md', 'unmodelled_report.md')
             for line in (results / report).read_text().splitlines()}
    guide = (ROOT / 'docs' / 'guide.md').read_text()
    quoted = [line[2:] for line in guide.splitlines() if line.startswith('> ')]
    assert len(quoted) >= 6 and all(q in lines for q in quoted)

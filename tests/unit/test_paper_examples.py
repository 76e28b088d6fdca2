"""The paper's examples: loop files, stability claims against characteristic polynomials, the
``analyze``/``qft``/``paper`` command contracts and the reproduction report."""
import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from dr_ugv_control import analysis_commands
from dr_ugv_control.lifting import spectral_radius
from dr_ugv_control.loopfile import load_loop
from dr_ugv_control.loops import loop_parts, periodic_loop
from dr_ugv_control.paper import reproduce
from dr_ugv_control.synthesis import design

LOOPS = Path(__file__).resolve().parents[2] / 'src' / 'dr_ugv_control' / 'loops'


def _rho(name, strategy, plant='real'):
    return spectral_radius(periodic_loop(loop_parts(design(load_loop(LOOPS / name)), plant), strategy))


def test_loop_files_hold_the_papers_numbers():
    e1 = load_loop(LOOPS / 'example1_real.yaml')
    s = 1j * 0.37
    real = complex(e1.plant(s))
    assert real == pytest.approx(1.5 / ((s + 0.5) * (s + 1.5)) * (10 * s + 1) / (100 * s + 1))
    assert (e1.T, e1.N) == (0.1, 3)
    for name, gain, pole in (('example2_real.yaml', 0.13, 0.92), ('example2_real_b.yaml', 0.4, 0.96)):
        e2 = load_loop(LOOPS / name)
        z = 1.1 + 0.3j
        assert complex(e2.plant(z)) == pytest.approx(gain / (z ** 3 * (z - pole)))
        assert complex(e2.model(z)) == pytest.approx(0.15 / (z - 0.9))
        assert (e2.T, e2.N) == (1, 4)
    u = load_loop(LOOPS / 'ugv_mismatch.yaml')
    assert complex(u.model(2j)) == pytest.approx(0.2 / (0.4j + 1))


def test_example2_single_rate_unstable_with_real_plant():
    """ρ(fast) = (largest root of (z-1) z^3 (z-0.92) + 0.13 (3.5z - 3))^4 > 1; IC and MBDR stable."""
    char = np.polyadd(np.polymul([1, -1], [1, -0.92, 0, 0, 0]), 0.13 * np.array([3.5, -3]))
    assert _rho('example2_real.yaml', 'fast') == pytest.approx(np.abs(np.roots(char)).max() ** 4)
    assert _rho('example2_real.yaml', 'fast') > 1
    assert _rho('example2_real.yaml', 'ic') < 1 and _rho('example2_real.yaml', 'mbdr') < 1


def test_example2_second_real_plant_ic_unstable():
    assert _rho('example2_real_b.yaml', 'ic') > 1


def _run(argv, capsys):
    parser = argparse.ArgumentParser()
    analysis_commands.add_subcommands(parser.add_subparsers(dest='command'))
    args = parser.parse_args(argv)
    assert args.func(args) == 0
    return capsys.readouterr().out


def test_analyze_json_contract(capsys):
    out = json.loads(_run(['analyze', str(LOOPS / 'example2_real.yaml'), '--strategy', 'fast',
                           '--omega', '0.1,1', '--json'], capsys))
    assert set(out) == {'spectral_radius', 'stable', 'freqresp'}
    assert out['stable'] is False and out['spectral_radius'] > 1
    assert out['freqresp']['omega'] == [0.1, 1.0]
    d = json.loads(_run(['analyze', str(LOOPS / 'ugv.yaml'), '--strategy', 'fast', '--input', 'disturbance',
                         '--omega', '1e-6', '--json'], capsys))
    assert abs(complex(d['freqresp']['re'][0], d['freqresp']['im'][0])) < 1e-4   # integral action: S(0) = 0


def test_analyze_refuses_frequencies_above_nyquist():
    parser = argparse.ArgumentParser()
    analysis_commands.add_subcommands(parser.add_subparsers(dest='command'))
    args = parser.parse_args(['analyze', str(LOOPS / 'ugv.yaml'), '--strategy', 'ic', '--omega', '40'])
    with pytest.raises(argparse.ArgumentTypeError, match='Nyquist'):
        args.func(args)


def test_qft_json_and_plot(capsys, tmp_path):
    png = tmp_path / 'q.png'
    out = json.loads(_run(['qft', str(LOOPS / 'ugv_mismatch.yaml'), '--mu', '0.6', '--delta-w0', '1.5',
                           '--strategy', 'ic', '--strategy', 'mbdr', '--omega', '0.2,1,5',
                           '--plot', str(png), '--json'], capsys))
    assert set(out['strategies']) == {'ic', 'mbdr'}
    assert out['margins']['gm'] == pytest.approx(2.5)
    assert png.stat().st_size > 10_000
    ic = out['strategies']['ic']
    assert ic['disturbance_ok'][0] is False and ic['gain_ranges'] == []


def test_paper_reproduction_writes_figures_and_report(tmp_path):
    claims = reproduce(tmp_path, LOOPS)
    for fig in (10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 22):
        assert list(tmp_path.glob(f'fig{fig}_*.png')), fig
    report = (tmp_path / 'report.md').read_text()
    assert report.count('| Ex.') + report.count('| UGV') >= len(claims)
    verdicts = {c.where: c.verdict for c in claims}
    assert verdicts['Ex. 1, Fig. 10'] == 'agrees'
    assert verdicts['Ex. 2, Fig. 17'] == 'agrees'

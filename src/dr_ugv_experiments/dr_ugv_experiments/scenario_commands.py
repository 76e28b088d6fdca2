"""``dr-ugv scenario run | compare | replay``: the H-path runs through the node graph, recorded."""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
import threading
import time
from pathlib import Path

import yaml

from dr_ugv_bringup.stack import DEFAULT_SCENARIO

__all__ = ['add_subcommands', 'add_jobs']
# The handlers import the runner (rclpy), the scenarios (python-control) and the analysis when they run:
# `dr-ugv --help` and an argument error answer without them.


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    scenario = sub.add_parser('scenario', help='run the H-path scenario through the ROS 2 node graph')
    verbs = scenario.add_subparsers(dest='verb', required=True, metavar='VERB')

    p = verbs.add_parser(
        'run', help='one run, recorded to a bag',
        description='Start the simulator, the sensor gate, the planner, both wheel controllers and the '
                    'recorder (in one graph_host process, or with --processes a process each; their own '
                    'DDS domain), run them in lockstep on /clock '
                    'as fast as the machine allows (or at wall-clock pace), stop at the goal or the '
                    'duration limit, and report the run from its bag.')
    p.add_argument('scenario', metavar='SCENARIO', nargs='?', default=DEFAULT_SCENARIO,
                   help=f'scenario file (YAML; default {DEFAULT_SCENARIO}, installed)')
    p.add_argument('--strategy', help='override the strategy (fast, ic, ic-realign, mbdr)')
    p.add_argument('--N', type=int, help='override N')
    p.add_argument('--out', metavar='BAG', help='bag folder (default bags/<scenario>/<run>, from the working '
                                                'directory)')
    p.add_argument('--realtime', action='store_true', help='wall-clock pace instead of lockstep')
    p.add_argument('--namespace', type=_namespace, default=None, metavar='NS',
                   help='the whole run under this ROS namespace, e.g. /robot1 (the bag names its topics so)')
    add_processes(p)
    p.set_defaults(func=_run)

    p = verbs.add_parser(
        'compare', help='the strategy x N x case grid of the scenario, then the comparison table',
        description="Run every run of the scenario's compare grid, then print the table of `bag report` "
                    'with the first run as the baseline; writes report.json, report.csv and plots/.')
    p.add_argument('scenario', metavar='SCENARIO', nargs='?', default=DEFAULT_SCENARIO,
                   help=f'scenario file (YAML; default {DEFAULT_SCENARIO}, installed)')
    p.add_argument('--out', metavar='DIR', help='bags and report folder (default bags/<scenario>)')
    p.add_argument('--realtime', action='store_true', help='wall-clock pace instead of lockstep')
    add_jobs(p, 'runs at once, on a local Dask cluster (default: one per CPU; 1: one after the other, '
                'without Dask); the figures do not depend on it')
    add_processes(p)
    p.add_argument('--fresh', action='store_true',
                   help='run every run again (by default a run whose bag in --out is complete and was made '
                        'from this very scenario, path and code is kept, not run again)')
    p.set_defaults(func=_compare)

    p = verbs.add_parser(
        'replay', help='re-run the scenario stored in a bag and check it reproduces the recorded messages',
        description='Read the scenario from the bag, run it again for the same number of periods, and '
                    'compare every topic message by message with the recording.')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--out', metavar='BAG', help='bag folder of the new run (default BAG.replay)')
    add_processes(p)
    p.set_defaults(func=_replay)


def _overridden(args):
    from dr_ugv_experiments.scenario import load_scenario
    scn = load_scenario(args.scenario)
    changes = {k: v for k, v in (('strategy', args.strategy), ('N', args.N)) if v is not None}
    return scn.with_overrides(**changes) if changes else scn


def _guard(verb: str, fn, resume: bool = False) -> int:
    from dr_ugv_bag import BagError
    from dr_ugv_experiments.runner import RunError
    from dr_ugv_experiments.scenario import ScenarioError
    try:
        return fn()
    except (ScenarioError, RunError, BagError) as exc:
        print(f'dr-ugv scenario {verb}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        again = ': the same command resumes, with the runs it lacks' if resume else ''
        print(f'dr-ugv scenario {verb}: interrupted; every finished run\'s bag is kept{again}',
              file=sys.stderr)
        return 130


def _namespace(text: str) -> str:
    """A ROS namespace (rcl's rule, less its ~ and substitutions): /name[/name...]."""
    if not re.fullmatch(r'(/[A-Za-z_][A-Za-z0-9_]*)+', text):
        raise argparse.ArgumentTypeError(f'{text!r} is not a ROS namespace (expected /name or /name/name, '
                                         'letters, digits and _, not starting with a digit)')
    return text


def _run(args) -> int:
    from dr_ugv_analysis import analyze_bags
    from dr_ugv_experiments.runner import run_scenario
    from dr_ugv_experiments.scenario import run_name

    def go() -> int:
        scn = _overridden(args)
        bag = Path(args.out) if args.out else Path('bags') / scn.name / run_name(scn, scn.name)
        result = run_scenario(scn, bag, realtime=args.realtime, namespace=args.namespace or '',
                              hosted=_hosted(args))
        goal = 'reached' if result.goal_reached else 'not reached'
        pace = '' if args.realtime else 'lockstep '
        print(f'{bag}: {result.periods} periods, {result.sim_time:.1f} s simulated in '
              f'{result.wall_time:.1f} s ({pace}at {result.speed:.0f}x real time), goal {goal}')
        return _report(*analyze_bags([bag]), None)
    return _guard('run', go)


def add_jobs(parser: argparse.ArgumentParser, help: str) -> None:
    """The ``--jobs J`` option (a whole number >= 1, default one per CPU) of the commands that run on Dask."""
    parser.add_argument('--jobs', type=_jobs, default=len(os.sched_getaffinity(0)), metavar='J', help=help)


def add_processes(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--processes', action='store_true',
                        help="lockstep runs with a process per node, as on a robot, instead of each run's "
                             'nodes in one graph_host process (one context and one executor, each node built '
                             'with its own command line: the same messages, faster alone and side by side); '
                             'a real-time run always has a process per node')


def _hosted(args) -> bool:
    """Whether the run's nodes go in one graph_host (lockstep runs, unless --processes)."""
    return not (args.processes or getattr(args, 'realtime', False))     # replay has no --realtime


def _jobs(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f'expected a whole number >= 1, got {text!r}')
    return int(text)


def _compare(args) -> int:
    from dr_ugv_experiments.parallel import run_all
    from dr_ugv_experiments.scenario import grid, load_scenario

    def go() -> int:
        scn = load_scenario(args.scenario)
        out = Path(args.out) if args.out else Path('bags') / scn.name
        runs = [(name, run, out / name) for name, run in grid(scn)]
        kept = _kept(runs, args.fresh)
        todo = [run for run in runs if run[0] not in kept]
        for name in kept:
            print(f'dr-ugv scenario: {name}: kept (its bag is complete, from this scenario, path and code)',
                  file=sys.stderr)
        with _Progress([name for name, _, _ in todo]) as shown:
            analysed = dict(zip([name for name, _, _ in todo], run_all(
                todo, args.jobs, args.realtime, shown.done, then=_analysed, progress=shown.progress,
                hosted=_hosted(args), log=out / 'dask.log'), strict=True))
        reported, failed = [], []       # a run that failed, or whose bag was refused, costs itself only
        for name, _, _ in runs:
            if name in kept:
                reported.append(kept[name])
                continue
            outcome = analysed[name]
            if isinstance(outcome, Exception):
                failed.append(f'{name}: {outcome}')
                continue
            result, analysis = outcome
            if result.retried:
                print(f'dr-ugv scenario: {name}: started again on a fresh domain after: {result.retried}',
                      file=sys.stderr)
            (failed.append(f'{name}: {analysis}') if isinstance(analysis, Exception) else
             reported.append(analysis))
        return _report(reported, failed, out)
    return _guard('compare', go, resume=True)


def _kept(runs: list, fresh: bool) -> dict:
    """The analyses of the runs whose bag is there, complete and made from the very scenario (path file
    contents included) and code of this run (its run_key); every other bag there (``fresh``: every one) is
    set aside as ``<bag>.previous``, to be run again."""
    from dr_ugv_analysis import analyze_bags
    from dr_ugv_bag import open_bag
    from dr_ugv_experiments.fingerprint import run_key
    from dr_ugv_experiments.runner import set_aside
    kept = {}
    for name, scn, bag in runs:
        if not bag.exists():
            continue
        if fresh:
            set_aside(bag, 'previous')
            continue
        analysed, _ = analyze_bags([bag])
        if analysed and analysed[0].report.complete and \
                open_bag(bag).custom_data.get('run_key') == run_key(scn):
            kept[name] = analysed[0]
        else:
            set_aside(bag, 'previous')
    return kept


class _Progress:
    """``[i/n] run NAME`` as each run starts, a bar (on a terminal) of the runs done with the simulated time
    and speed of those going, and a line for each run that ends. Told from two threads (Dask's events)."""

    def __init__(self, names: list[str]):
        from tqdm import tqdm
        self.names, self.write = names, tqdm.write
        self.bar = tqdm(total=len(names), unit='run', file=sys.stderr, disable=None, dynamic_ncols=True)
        self.going: dict[int, tuple[float, float]] = {}       # run -> (wall start, simulated time)
        self.lock = threading.Lock()

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()

    def progress(self, i: int, t: float | None) -> None:
        with self.lock:
            if t is None:
                self.going[i] = (time.monotonic(), 0.0)
                self.write(f'[{i + 1}/{len(self.names)}] run {self.names[i]}', file=sys.stderr)
            elif i in self.going:
                self.going[i] = (self.going[i][0], t)
            self._show()

    def done(self, i: int, name: str, analysed) -> None:
        if isinstance(analysed, Exception):
            line = f'failed: {analysed}'
        else:
            result = analysed[0]
            line = (f'{result.sim_time:.1f} s simulated in {result.wall_time:.1f} s, goal '
                    f'{"reached" if result.goal_reached else "not reached"}'
                    + (' (started twice: the first start stalled)' if result.retried else ''))
        with self.lock:
            self.going.pop(i, None)
            self.bar.update(1)
            self.write(f'[{i + 1}/{len(self.names)}] {name}: {line}', file=sys.stderr)
            self._show()

    def _show(self) -> None:
        now = time.monotonic()
        self.bar.set_postfix_str('; '.join(f'{self.names[i]} {t:.0f} s at {t / max(now - start, 1e-9):.0f}x'
                                           for i, (start, t) in sorted(self.going.items())))


def _analysed(result):
    """A run's result and its bag's analysis (or the BagError that refused it, or the numerical failure):
    done in the run's worker."""
    from dr_ugv_analysis import analyze_bags
    from dr_ugv_base.errors import numerical_failure, strict_numerics
    try:
        with strict_numerics():
            runs, errors = analyze_bags([result.bag])
    except (RuntimeWarning, UserWarning) as warning:
        return result, ArithmeticError(f'{result.bag}: {numerical_failure(warning)}')
    return result, (runs + errors)[0]


def _report(runs: list, errors: list, out: Path | None) -> int:
    from dr_ugv_analysis import format_summary, format_table, report_json, write_csv
    from dr_ugv_base.yamlio import write_output
    for err in errors:
        print(f'dr-ugv scenario: {err}', file=sys.stderr)
    reports = [r.report for r in runs]
    if not reports:
        print(f'dr-ugv scenario: no run to report ({len(errors)} failed)', file=sys.stderr)
        return 1
    print(format_summary(reports, 0) if len(reports) > 1 else format_table(reports, 0))
    if out is not None:
        write_output(out / 'report.txt', format_table(reports, 0) + '\n')
        write_output(out / 'report.json', json.dumps(report_json(reports, 0), indent=1))
        write_csv(reports, out / 'report.csv', 0)
        from dr_ugv_analysis.plots import plot_runs
        plot_runs(runs, out / 'plots')
        print(f'wrote {out}/: report.txt (every figure), report.json, report.csv, plots/', file=sys.stderr)
    return 1 if errors else 0


def _replay(args) -> int:

    from dr_ugv_bag import BagError, open_bag
    from dr_ugv_bag.comparison import compare_bags, last_clock
    from dr_ugv_base.share import resolve
    from dr_ugv_base.yamlio import load, why_not
    from dr_ugv_experiments.runner import run_scenario
    from dr_ugv_experiments.scenario import parse_scenario

    def go() -> int:
        bag = open_bag(args.bag)
        text = bag.custom_data.get('scenario_yaml')
        if not text:
            raise BagError(bag.path, 'no scenario in the custom data (not recorded by dr-ugv scenario run)')
        base = Path(bag.custom_data['scenario_dir']) if 'scenario_dir' in bag.custom_data \
            else resolve(DEFAULT_SCENARIO).parent
        try:
            data = load(text)
        except yaml.YAMLError as exc:
            raise BagError(bag.path, f'the scenario in its custom data: {why_not(exc)}') from None
        scn = parse_scenario(data, f'{bag.path} (custom data)', base=base)
        last = last_clock(bag)
        out = Path(args.out) if args.out else bag.path.with_name(bag.path.name + '.replay')
        run_scenario(scn, out, duration=last, hosted=_hosted(args))
        problems = compare_bags(bag.path, out)
        for line in problems:
            print(line)
        print(f'{out}: {"reproduces" if not problems else "differs from"} {bag.path}')
        return 1 if problems else 0
    return _guard('replay', go)

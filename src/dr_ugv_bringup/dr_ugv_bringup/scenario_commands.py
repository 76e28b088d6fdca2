"""``dr-ugv scenario run | compare | replay``: the H-path runs through the node graph, recorded."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml
from rosbags.typesys import Stores, get_typestore

from dr_ugv_control.share import resolve

from .bagio import BagError, open_bag, read_raw
from .metrics import analyze_bags, format_summary, format_table, report_json, write_csv
from .runner import RunError, run_scenario
from .scenario import ScenarioError, grid, load_scenario, parse_scenario, run_name
from .stack import DEFAULT_SCENARIO
from .stamps import stamps_ns
from .verify import PUBLISH_COUNTS, RUN_OUTCOME

__all__ = ['add_subcommands', 'compare_bags']

SCENARIO_ERRORS = (ScenarioError, RunError, BagError)
# What the nodes and the runner say about a run, not its messages: a replay stopped at the same period as a
# run stopped at its goal ends differently and publishes a few periods' fewer messages.
STATEMENTS = {PUBLISH_COUNTS, RUN_OUTCOME}


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    scenario = sub.add_parser('scenario', help='run the H-path scenario through the ROS 2 node graph')
    verbs = scenario.add_subparsers(dest='verb', required=True, metavar='VERB')

    p = verbs.add_parser(
        'run', help='one run, recorded to a bag',
        description='Start the simulator, the sensor gate, the planner, both wheel controllers and the '
                    'recorder as separate processes (their own DDS domain), run them in lockstep on /clock '
                    'as fast as the machine allows (or at wall-clock pace), stop at the goal or the '
                    'duration limit, and report the run from its bag.')
    p.add_argument('scenario', metavar='SCENARIO', nargs='?', default=DEFAULT_SCENARIO,
                   help=f'scenario file (YAML; default {DEFAULT_SCENARIO}, installed)')
    p.add_argument('--strategy', help='override the strategy (fast, ic, ic-realign, mbdr)')
    p.add_argument('--N', type=int, help='override N')
    p.add_argument('--out', metavar='BAG', help='bag folder (default bags/<scenario>/<run>, from the working '
                                                'directory)')
    p.add_argument('--realtime', action='store_true', help='wall-clock pace instead of lockstep')
    p.set_defaults(func=_run)

    p = verbs.add_parser(
        'compare', help='the strategy x N x case grid of the scenario, then the comparison table',
        description="Run every run of the scenario's compare grid, then print the table of `bag report` "
                    'with the first run as the baseline; writes report.json, report.csv and plots/.')
    p.add_argument('scenario', metavar='SCENARIO', nargs='?', default=DEFAULT_SCENARIO,
                   help=f'scenario file (YAML; default {DEFAULT_SCENARIO}, installed)')
    p.add_argument('--out', metavar='DIR', help='bags and report folder (default bags/<scenario>)')
    p.add_argument('--realtime', action='store_true', help='wall-clock pace instead of lockstep')
    p.set_defaults(func=_compare)

    p = verbs.add_parser(
        'replay', help='re-run the scenario stored in a bag and check it reproduces the recorded messages',
        description='Read the scenario from the bag, run it again for the same number of periods, and '
                    'compare every topic message by message with the recording.')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--out', metavar='BAG', help='bag folder of the new run (default BAG.replay)')
    p.set_defaults(func=_replay)


def _overridden(args):
    scn = load_scenario(args.scenario)
    changes = {k: v for k, v in (('strategy', args.strategy), ('N', args.N)) if v is not None}
    return scn.with_overrides(**changes) if changes else scn


def _guard(verb: str, fn) -> int:
    try:
        return fn()
    except SCENARIO_ERRORS as exc:
        print(f'dr-ugv scenario {verb}: {exc}', file=sys.stderr)
        return 1


def _run(args) -> int:
    def go() -> int:
        scn = _overridden(args)
        bag = Path(args.out) if args.out else Path('bags') / scn.name / run_name(scn, scn.name)
        result = run_scenario(scn, bag, realtime=args.realtime)
        goal = 'reached' if result.goal_reached else 'not reached'
        print(f'{bag}: {result.periods} periods, {result.sim_time:.1f} s simulated in '
              f'{result.wall_time:.1f} s (lockstep at {result.speed:.0f}x real time), goal {goal}')
        return _report([bag], None)
    return _guard('run', go)


def _compare(args) -> int:
    def go() -> int:
        scn = load_scenario(args.scenario)
        out = Path(args.out) if args.out else Path('bags') / scn.name
        bags = []
        for name, run in grid(scn):
            bag = out / name
            result = run_scenario(run, bag, realtime=args.realtime)
            print(f'{name}: {result.sim_time:.1f} s simulated in {result.wall_time:.1f} s, goal '
                  f"{'reached' if result.goal_reached else 'not reached'}", file=sys.stderr)
            bags.append(bag)
        return _report(bags, out)
    return _guard('compare', go)


def _report(bags: list[Path], out: Path | None) -> int:
    runs, errors = analyze_bags(bags)
    for err in errors:
        print(f'dr-ugv scenario: {err}', file=sys.stderr)
    reports = [r.report for r in runs]
    print(format_summary(reports, 0) if len(reports) > 1 else format_table(reports, 0))
    if out is not None and reports:
        (out / 'report.txt').write_text(format_table(reports, 0) + '\n')
        (out / 'report.json').write_text(json.dumps(report_json(reports, 0), indent=1))
        write_csv(reports, out / 'report.csv', 0)
        from .bagplots import plot_runs
        plot_runs(runs, out / 'plots')
        print(f'wrote {out}/: report.txt (every figure), report.json, report.csv, plots/', file=sys.stderr)
    return 1 if errors else 0


def _replay(args) -> int:
    def go() -> int:
        bag = open_bag(args.bag)
        text = bag.custom_data.get('scenario_yaml')
        if not text:
            raise BagError(bag.path, 'no scenario in the custom data (not recorded by dr-ugv scenario run)')
        base = Path(bag.custom_data['scenario_dir']) if 'scenario_dir' in bag.custom_data \
            else resolve(DEFAULT_SCENARIO).parent
        scn = parse_scenario(yaml.safe_load(text), f'{bag.path} (custom data)', base=base)
        last = _last_clock(bag)
        out = Path(args.out) if args.out else bag.path.with_name(bag.path.name + '.replay')
        run_scenario(scn, out, duration=last)
        problems = compare_bags(bag.path, out)
        for line in problems:
            print(line)
        print(f'{out}: {"reproduces" if not problems else "differs from"} {bag.path}')
        return 1 if problems else 0
    return _guard('replay', go)


def _last_clock(bag) -> float:
    """The run's last simulated time (s): its newest /clock."""
    clocks = read_raw(bag, ['/clock'])['/clock']
    if not len(clocks):
        raise BagError(bag.path, 'no /clock message: cannot tell how long the run was')
    return int(stamps_ns(clocks.buf, clocks.starts, clocks.lengths, 'rosgraph_msgs/msg/Clock').max()) * 1e-9


def compare_bags(original: Path, replayed: Path) -> list[str]:
    """Message-by-message differences between two runs of a scenario (empty: identical).

    Messages are compared by content: each is decoded and serialized again by rosbags, because DDS
    leaves the CDR alignment padding uninitialized, so equal messages need not have equal bytes. Messages
    with a stamp (dr_ugv_bringup.stamps) are compared up to the period before the last one both runs
    reached (its downstream messages may be cut by the stop), ordered by stamp (several nodes publish
    /diagnostics, in any interleaving); messages without one in the order they were published, over the
    messages both runs have, and the counts may differ by one period's worth (a run stopped by a signal
    may end a period before the other). The :data:`STATEMENTS` are not compared.
    """
    a, b = open_bag(original), open_bag(replayed)
    store = get_typestore(Stores.ROS2_JAZZY)
    raws = {bag.path: read_raw(bag, sorted(bag.topics)) for bag in (a, b)}
    last = min(_last_stamp(raws[bag.path]['/clock'], bag) for bag in (a, b))
    problems = []
    for n in sorted((set(a.topics) | set(b.topics)) - STATEMENTS):
        if n not in a.topics or n not in b.topics:
            problems.append(f'{n}: only in {"the replay" if n in b.topics else "the original"}')
            continue
        msgtype = a.topics[n].msgtype

        def content(raw, msgtype=msgtype):
            return [bytes(store.serialize_cdr(store.deserialize_cdr(bytes(raw.message(i)), msgtype), msgtype))
                    for i in range(len(raw))]
        ra, rb = raws[a.path][n], raws[b.path][n]
        sa, sb = (stamps_ns(r.buf, r.starts, r.lengths, msgtype) for r in (ra, rb))
        if len(sa) and len(sb) and (sa >= 0).all() and (sb >= 0).all():
            ma, mb = (sorted((int(t), c) for t, c in zip(st, content(r), strict=True) if t <= last)
                      for st, r in ((sa, ra), (sb, rb)))
            if ma != mb:
                first = next((i for i, (x, y) in enumerate(zip(ma, mb, strict=False)) if x != y),
                             min(len(ma), len(mb)))
                problems.append(f'{n}: message {first} differs ({len(ma)} and {len(mb)} up to the last '
                                'common period)')
            continue
        ca, cb = content(ra), content(rb)
        first = next((i for i, (x, y) in enumerate(zip(ca, cb, strict=False)) if x != y), None)
        per_period = max(1, round(len(ca) / max(len(raws[a.path]['/clock']), 1)))
        if first is not None:
            problems.append(f'{n}: message {first} differs')
        elif abs(len(ca) - len(cb)) > per_period + 1:
            problems.append(f'{n}: {len(ca)} messages recorded, {len(cb)} replayed')
    return problems


def _last_stamp(clocks, bag) -> int:
    """The stamp (ns) of the run's last complete period: the one before its last /clock."""
    stamps = np.sort(stamps_ns(clocks.buf, clocks.starts, clocks.lengths, 'rosgraph_msgs/msg/Clock'))
    if len(stamps) < 2:
        raise BagError(bag.path, 'fewer than two /clock messages: cannot tell how long the run was')
    return int(stamps[-2])

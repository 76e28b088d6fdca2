"""``dr-ugv bag report | salvage | replay``: recorded runs from the command line."""
from __future__ import annotations

import argparse
import json
import sys

from dr_ugv_control.commands import output_file

__all__ = ['add_subcommands']
# The handlers import the bag modules when they run: `dr-ugv --help` answers without them.


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    bag = sub.add_parser('bag', help='report on, salvage or replay recorded runs (rosbag2 bags on MCAP)')
    verbs = bag.add_subparsers(dest='verb', required=True, metavar='VERB')

    p = verbs.add_parser(
        'report', help='tracking error and energy of each run, side by side',
        description='For each bag, from the bag alone, once it is verified complete (every period of '
                    'every per-period topic, published = recorded, a run that ended in order, valid CRCs): '
                    'strategy, N, completion, cross-track error against '
                    'the recorded path (RMS, mean |e|, P95, max), heading error, wheel-speed tracking '
                    'error, sensor samples and energy, motor energy (integral of V i), time in dead zone '
                    'and saturation; relative change of each figure against the baseline run.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag folders')
    p.add_argument('--baseline', type=int, default=0, metavar='I', help='index of the baseline run')
    p.add_argument('--json', action='store_true', help='print {"runs": [...]} instead of the table')
    p.add_argument('--csv', metavar='FILE', type=output_file, help='also write the table as CSV')
    p.add_argument('--plot', metavar='DIR', help='write trajectories, wheel speeds and energy figures')
    p.add_argument('--allow-incomplete', action='store_true',
                   help='report a bag that fails its verification too, marked INCOMPLETE with its defects '
                        '(by default it is refused)')
    p.set_defaults(func=_report)

    p = verbs.add_parser(
        'salvage', help='recover a bag whose recorder was killed',
        description='Read every complete chunk of the .mcap of a bag whose recorder died (no summary, '
                    'no metadata.yaml) and rewrite a valid bag. Without --out the bag is repaired in place '
                    '(the damaged file is kept as *.mcap.crashed).')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--out', metavar='DIR', help='write the recovered bag here instead')
    p.set_defaults(func=_salvage)

    p = verbs.add_parser(
        'replay', help='publish a recorded run back onto its topics, with /clock',
        description='Publish the recorded messages (raw CDR) at their recorded pace times --rate, with the '
                    "recorded /clock (or one made from the receive times), so that a node under test can "
                    'run again against recorded measurements with use_sim_time:=true.')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--rate', type=float, default=1.0, help='pace factor (inf: as fast as possible)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    p.add_argument('--wait', type=float, default=2.0, metavar='S',
                   help='wait at most this long for every topic to have a subscriber (default 2 s)')
    p.set_defaults(func=_replay)


def _report(args) -> int:
    from dr_ugv_analysis import analyze_bags, format_table, report_json, write_csv
    runs, errors = analyze_bags(args.bags, args.allow_incomplete)
    for err in errors:
        print(f'dr-ugv bag report: {err}', file=sys.stderr)
    reports = [run.report for run in runs]
    if reports:
        if not 0 <= args.baseline < len(reports):
            raise argparse.ArgumentTypeError(f'--baseline {args.baseline}: out of range (the runs are 0 to '
                                             f'{len(reports) - 1})')
        baseline = args.baseline
        if args.json:
            print(json.dumps(report_json(reports, baseline)))
        else:
            print(format_table(reports, baseline))
        if args.csv:
            write_csv(reports, args.csv, baseline)
        if args.plot:
            from dr_ugv_analysis.plots import plot_runs
            for path in plot_runs(runs, args.plot):
                print(f'wrote {path}', file=sys.stderr)
    return 1 if errors else 0


def _replay(args) -> int:
    from dr_ugv_bag import BagError
    from dr_ugv_bag.player import replay
    try:
        result = replay(args.bag, args.rate, args.topics, args.wait)
    except BagError as exc:
        print(f'dr-ugv bag replay: {exc}', file=sys.stderr)
        return 1
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    print(f'replayed {result.messages} messages on {len(result.per_topic)} topics '
          f'({result.duration_s:.1f} s of the bag)')
    if result.skipped:
        print(f'skipped (message type not installed): {", ".join(result.skipped)}', file=sys.stderr)
    return 0


def _salvage(args) -> int:
    import numpy as np

    from dr_ugv_bag import BagError, salvage
    from dr_ugv_bag.verify import period_ranges
    try:
        result = salvage(args.bag, args.out)
    except BagError as exc:
        print(f'dr-ugv bag salvage: {exc}', file=sys.stderr)
        return 1
    lost = (f'{result.bytes_lost} damaged or cut bytes skipped in {len(result.damaged)} place(s), at byte '
            + ', '.join(str(b) for b, _ in result.damaged[:5])) if result.damaged else 'no damaged byte'
    print(f'salvaged {result.messages_saved} messages into {result.bag} ({lost})')
    if result.lost_periods:
        ks = np.array(result.lost_periods)
        print(f'periods lost on some per-period topic: {period_ranges(ks)} ({len(ks)} periods)')
    return 0

"""The ``dr-ugv`` command line: one entry point, one subcommand per job."""
from __future__ import annotations

import argparse
import sys

from dr_ugv_base.errors import numerical_failure, strict_numerics
from dr_ugv_control import analysis_commands
from dr_ugv_control import commands as control_commands
from dr_ugv_control.commands import ArgumentParser, core_errors
from dr_ugv_experiments import bag_commands, scenario_commands, study_commands

DESCRIPTION = """\
Dual-rate wheel-speed control for a differential-drive UGV whose output (wheel speed and
position) is measured only every N fast periods T (Salt et al., "Multirate control strategies
for avoiding sample losses"). Strategies: fast (single-rate PI at T, every sample measured),
ic (dual-rate inferential control: a model fills the N-1 missing samples) and mbdr
(model-based dual-rate control: slow G1 at N*T, hold, fast G2 at T).
"""


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog='dr-ugv', description=DESCRIPTION,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    control_commands.add_subcommands(sub)
    analysis_commands.add_subcommands(sub)
    scenario_commands.add_subcommands(sub)
    bag_commands.add_subcommands(sub)
    study_commands.add_subcommands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with strict_numerics():
            return args.func(args)
    except (RuntimeWarning, UserWarning) as warning:     # raised by strict_numerics only
        print(f'dr-ugv {_command(args)}: {numerical_failure(warning)}', file=sys.stderr)
        return 1
    except argparse.ArgumentTypeError as exc:
        parser.exit(2, f'dr-ugv {_command(args)}: error: {exc}\n')
    except Exception as exc:
        if not isinstance(exc, core_errors()):
            raise
        if isinstance(exc, OSError):     # a file that cannot be written (or read) where the command works
            exc = f'{exc.filename}: {exc.strerror}' if exc.filename else exc
        print(f'dr-ugv {_command(args)}: {exc}', file=sys.stderr)
        return 1


def _command(args: argparse.Namespace) -> str:
    """The command as typed: ``bag report``, ``design``."""
    return ' '.join(part for part in (args.command, getattr(args, 'verb', None)) if part)


if __name__ == '__main__':
    sys.exit(main())

"""DDS domains claimed, not derived: a graph runs on a domain no other graph of this user uses meanwhile.

A claim is an exclusive ``flock`` on ``<run dir>/<id>.lock`` (the run dir:
``$XDG_RUNTIME_DIR/dr-ugv/domains``, else ``<tmp>/dr-ugv-<uid>/domains``). The kernel drops the lock
when the last descriptor of it closes, so a claim ends with its holder on any exit, SIGKILL included;
the graph's node processes inherit the descriptor (:class:`~.graph.Graph`), so the domain stays claimed
until the last of them has exited too.
Among the free domains the one claimed longest ago is taken: the participants of a graph that just ended
linger in discovery for a while, and would satisfy the next graph's start checks. No ROS import.
"""
from __future__ import annotations

import errno
import fcntl
import os
import tempfile
from pathlib import Path

__all__ = ['DOMAINS', 'DomainClaim', 'NoFreeDomain', 'claim_domain', 'run_dir']

# 0 is every ROS node's default; Fast DDS's ports (7400 + 250·id + …) stay valid on Linux up to 232.
DOMAINS = range(1, 101)


class NoFreeDomain(RuntimeError):
    """Every domain of :data:`DOMAINS` is claimed."""


def run_dir() -> Path:
    """The per-user folder of the domain locks (made, mode 0700, on first use)."""
    base = os.environ.get('XDG_RUNTIME_DIR') or os.path.join(tempfile.gettempdir(), f'dr-ugv-{os.getuid()}')
    folder = Path(base) / ('dr-ugv/domains' if os.environ.get('XDG_RUNTIME_DIR') else 'domains')
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    return folder


class DomainClaim:
    """A claimed domain ``id``; ``fd`` is the locked descriptor (pass it to child processes to extend the
    claim to them). :meth:`release` (or leaving the ``with`` block) ends this process's hold."""

    def __init__(self, domain: int, fd: int):
        self.id = domain
        self.fd: int | None = fd

    def release(self) -> None:
        if self.fd is not None:
            os.utime(self.fd)                  # the release time: the domain is taken last for a while
            os.close(self.fd)                  # the lock goes with the last descriptor (children's too)
            self.fd = None

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __repr__(self) -> str:
        return f'DomainClaim({self.id})'


def claim_domain() -> DomainClaim:
    """Claim the free domain of :data:`DOMAINS` whose lock was touched longest ago (never: first)."""
    folder = run_dir()

    def touched(domain: int) -> float:
        try:
            return (folder / f'{domain}.lock').stat().st_mtime
        except FileNotFoundError:
            return 0.0
    for domain in sorted(DOMAINS, key=lambda d: (touched(d), d)):
        fd = os.open(folder / f'{domain}.lock', os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                continue
            raise
        os.utime(fd)                           # the claim time
        return DomainClaim(domain, fd)
    raise NoFreeDomain(f'every DDS domain {DOMAINS.start}..{DOMAINS.stop - 1} is claimed (locks in {folder})')

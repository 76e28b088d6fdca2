"""DDS domains are claimed (dr_ugv_experiments.domains): exclusive while held, by this process or another,
freed on any exit of the holder and of every process that inherited the lock, the least recently used
first."""
import os
import signal
import subprocess
import sys
import time

import pytest

from dr_ugv_experiments.domains import DOMAINS, NoFreeDomain, claim_domain, run_dir


@pytest.fixture(autouse=True)
def own_run_dir(tmp_path, monkeypatch):
    monkeypatch.setenv('XDG_RUNTIME_DIR', str(tmp_path))     # not the suite's real claims


HOLD = '''
import sys, time
from dr_ugv_experiments.domains import claim_domain
claim = claim_domain()
print(claim.id, flush=True)
time.sleep(60)
'''


def holder() -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([sys.executable, '-c', HOLD], stdout=subprocess.PIPE, text=True, env=os.environ)
    return proc, int(proc.stdout.readline())


def test_a_held_domain_is_never_claimed_again_until_its_holder_is_killed():
    proc, held = holder()
    try:
        mine = [claim_domain() for _ in range(len(DOMAINS) - 1)]     # every other domain
        assert held not in {c.id for c in mine}
        with pytest.raises(NoFreeDomain, match='every DDS domain 1..100 is claimed'):
            claim_domain()
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        assert claim_domain().id == held                           # the kernel dropped the lock
    finally:
        proc.kill()


def test_a_claim_passed_to_a_child_holds_until_the_child_exits_too():
    claim = claim_domain()
    child = subprocess.Popen(['sleep', '30'], pass_fds=(claim.fd,))
    try:
        claim.release()                                  # this process lets go; the child still holds it
        others = [claim_domain() for _ in range(len(DOMAINS) - 1)]
        assert claim.id not in {c.id for c in others}
        child.kill()
        child.wait()
        assert claim_domain().id == claim.id
    finally:
        child.kill()


def test_the_free_domain_claimed_longest_ago_comes_first():
    first = claim_domain()
    second = claim_domain()
    assert (first.id, second.id) == (1, 2)              # never claimed: in order
    first.release()
    time.sleep(0.01)
    second.release()
    for d in DOMAINS:                                    # every domain claimed once, then released, in order
        if d > 2:
            time.sleep(0.001)
            claim_domain().release()
    assert claim_domain().id == 1                        # released first, then 2
    assert claim_domain().id == 2
    assert (run_dir() / '1.lock').is_file()

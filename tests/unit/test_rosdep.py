"""`rosdep install --from-paths src --ignore-src` resolves on Jazzy: every key of every package.xml is a
package of this workspace, a key rosdistro has for Jazzy (../shared/reference/rosdep_jazzy_keys.txt, taken
from rosdistro's rosdep/base.yaml, python.yaml and jazzy/distribution.yaml), or one that this repository's
rosdep source defines (rosdep/dr_ugv.yaml, added as the README says), which never shadows rosdistro's."""
import importlib.metadata
import xml.etree.ElementTree as ET

import yaml

from conftest import ROOT

UPSTREAM = ROOT.parent / 'shared' / 'reference' / 'rosdep_jazzy_keys.txt'
OURS = ROOT / 'rosdep' / 'dr_ugv.yaml'
PACKAGES = {p.parent.name: p for p in (ROOT / 'src').glob('*/package.xml')}
DEPENDS = ('depend', 'build_depend', 'buildtool_depend', 'exec_depend', 'test_depend', 'build_export_depend')


def upstream_keys() -> set[str]:
    lines = UPSTREAM.read_text().splitlines()
    return {ln.strip() for ln in lines if ln.strip() and not ln.startswith('#')}


def keys(package_xml) -> set[str]:
    return {e.text.strip() for e in ET.parse(package_xml).getroot() if e.tag in DEPENDS}


def test_every_key_of_every_package_resolves():
    known, ours = upstream_keys(), set(yaml.safe_load(OURS.read_text()))
    unresolved = {(pkg, key) for pkg, xml in PACKAGES.items() for key in keys(xml)
                  if key not in known and key not in ours and key not in PACKAGES}
    assert unresolved == set()


def test_our_rosdep_source_adds_keys_only_and_each_names_a_pip_package_the_stack_installs():
    rules = yaml.safe_load(OURS.read_text())
    assert set(rules) & upstream_keys() == set()             # never shadows a rosdistro key
    used = set().union(*(keys(xml) for xml in PACKAGES.values()))
    assert set(rules) <= used                                # no key that no package needs
    for key, per_os in rules.items():
        assert set(per_os) == {'debian', 'ubuntu'}, key
        for rule in per_os.values():
            for name in rule['pip']['packages']:
                importlib.metadata.version(name)             # installed by scripts/setup.sh


def test_the_check_knows_a_key_that_does_not_resolve():
    """The keys the README's rosdep line once stopped on are not in rosdistro's list."""
    assert {'python3-dask', 'python3-mcap-pip', 'python3-control-pip'} - upstream_keys() == \
        {'python3-dask', 'python3-mcap-pip', 'python3-control-pip'}

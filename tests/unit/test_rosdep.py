"""`rosdep install --from-paths src --ignore-src` resolves on Jazzy: every key of every package.xml is a
package of this workspace, a rosdistro key for Jazzy (rosdep/jazzy_keys_used.txt, each checked against
rosdistro's full list, ../shared/reference/rosdep_jazzy_keys.txt, from its rosdep/base.yaml, python.yaml and
jazzy/distribution.yaml), or one that this repository's rosdep source defines (rosdep/dr_ugv.yaml, added
as docs/guide.md says), which never shadows rosdistro's."""
import importlib.metadata
import xml.etree.ElementTree as ET

import pytest
import yaml

from conftest import ROOT

ROSDISTRO = ROOT.parent / 'shared' / 'reference' / 'rosdep_jazzy_keys.txt'
USED = ROOT / 'rosdep' / 'jazzy_keys_used.txt'
OURS = ROOT / 'rosdep' / 'dr_ugv.yaml'
PACKAGES = {p.parent.name: p for p in (ROOT / 'src').glob('*/package.xml')}
DEPENDS = ('depend', 'build_depend', 'buildtool_depend', 'exec_depend', 'test_depend', 'build_export_depend')


def listed(path) -> set[str]:
    return {ln.strip() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith('#')}


def keys(package_xml) -> set[str]:
    return {e.text.strip() for e in ET.parse(package_xml).getroot() if e.tag in DEPENDS}


def used_keys() -> set[str]:
    return set().union(*(keys(xml) for xml in PACKAGES.values()))


def test_every_key_of_every_package_resolves():
    ours = set(yaml.safe_load(OURS.read_text()))
    unresolved = {(pkg, key) for pkg, xml in PACKAGES.items() for key in keys(xml)
                  if key not in listed(USED) and key not in ours and key not in PACKAGES}
    assert unresolved == set()
    assert listed(USED) <= used_keys()                       # the list holds no key nothing uses


@pytest.mark.skipif(not ROSDISTRO.is_file(), reason=f'rosdistro\'s key list is not beside this clone '
                                                     f'({ROSDISTRO})')
def test_the_keys_we_take_from_rosdistro_are_rosdistros_and_ours_are_not():
    rosdistro = listed(ROSDISTRO)
    assert listed(USED) - rosdistro == set()
    assert set(yaml.safe_load(OURS.read_text())) & rosdistro == set()       # never shadows a rosdistro key
    # the keys the guide's rosdep line once stopped on are indeed not rosdistro's
    assert {'python3-dask', 'python3-mcap-pip', 'python3-control-pip'} & rosdistro == set()


def test_our_rosdep_source_names_pip_packages_the_stack_installs():
    rules = yaml.safe_load(OURS.read_text())
    assert set(rules) <= used_keys()                         # no key that no package needs
    for key, per_os in rules.items():
        assert set(per_os) == {'debian', 'ubuntu'}, key
        for rule in per_os.values():
            for name in rule['pip']['packages']:
                importlib.metadata.version(name)             # installed by scripts/setup.sh

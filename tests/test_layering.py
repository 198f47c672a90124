"""The packages form layers: imports only go down, and each package.xml declares exactly the
ROS packages its Python code imports.

    tf_core (the model, pure numpy)  <-  tf_common (plumbing)  <-  tf_world, tf_vehicle,
    tf_metrics (nodes and tools)

tf_core imports no other tf_ package and no ROS package; tf_common none of the node
packages; tf_vehicle and tf_metrics nothing of tf_world, which imports neither of them.

Inside tf_core its parts form layers too, each importing only from those below it:

    params, state (and the data: presets, reference)  <-  road  <-  safety  <-  model  <-
    radio  <-  sim  <-  studies, pictures  <-  baseline  <-  run
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
PYTHON_PACKAGES = ('tf_core', 'tf_common', 'tf_world', 'tf_vehicle', 'tf_metrics')
# package -> the tf_ packages it must not import (the edges that would point up or across).
FORBIDDEN = {
    'tf_core': {'tf_msgs', 'tf_common', 'tf_world', 'tf_vehicle', 'tf_metrics'},
    'tf_common': {'tf_world', 'tf_vehicle', 'tf_metrics'},
    'tf_world': {'tf_vehicle', 'tf_metrics'},
    'tf_vehicle': {'tf_world', 'tf_metrics'},
    'tf_metrics': {'tf_world', 'tf_vehicle'},
}
# tf_core's parts (subpackages and top-level modules), bottom up; a part imports only its own
# modules and the parts of the layers below it.
CORE_LAYERS = (
    ('params', 'state', 'presets', 'reference'),
    ('road',),
    ('safety',),
    ('model',),
    ('radio',),
    ('sim',),
    ('studies', 'pictures'),
    ('baseline',),
    ('run',),
)


def is_ros_package(name: str) -> bool:
    """The imports a package.xml must declare: ROS packages (not pip/system modules)."""
    return (name.startswith('tf_') or name in ('rclpy', 'rcl_interfaces', 'builtin_interfaces',
                                               'launch', 'launch_ros')
            or name.endswith('_msgs'))


def launched(package: str) -> set[str]:
    """The ROS packages a package's launch files import or start nodes of
    (``package='...'``)."""
    found = set()
    for path in sorted((SRC / package / 'launch').glob('*.launch.py')):
        text = path.read_text()
        found |= set(imports(path.parent)) | set(re.findall(r"package='(\w+)'", text))
    return found


def imports(package_dir: Path) -> dict[str, set[str]]:
    """Top-level module -> the files (relative) importing it, for every module of a tree;
    imports inside functions count too."""
    found: dict[str, set[str]] = {}
    for path in sorted(package_dir.rglob('*.py')):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split('.')[0], set()).add(
                    str(path.relative_to(package_dir.parent)))
    return found


def back_edges(package: str, found: dict[str, set[str]]) -> list[str]:
    """'file imports module' for every import the layering forbids."""
    bad = FORBIDDEN[package] | ({'rclpy'} if package == 'tf_core' else set())
    if package == 'tf_core':
        bad |= {m for m in found if is_ros_package(m) and m != 'tf_core'}
    return sorted(f'{f} imports {m}' for m in bad & set(found) for f in found[m])


def core_part(module: str) -> str:
    """The part of tf_core that a dotted module path lies in ('tf_core.model.kernel': model)."""
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else ''


def core_imports(core_dir: Path) -> list[tuple[str, str, str]]:
    """(file, importing part, imported tf_core module) for every tf_core import in tf_core,
    relative ones resolved; imports inside functions count too."""
    found = []
    for path in sorted(core_dir.rglob('*.py')):
        rel = path.relative_to(core_dir.parent)
        package = list(rel.parent.parts)
        part = core_part('.'.join(rel.with_suffix('').parts))
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets = [node.module]
            elif isinstance(node, ast.ImportFrom) and node.level > 0:
                base = package[:len(package) - node.level + 1]
                if node.module:
                    targets = ['.'.join(base + node.module.split('.'))]
                else:
                    targets = ['.'.join(base + [a.name]) for a in node.names]
            else:
                continue
            found += [(str(rel), part, t) for t in targets if t.split('.')[0] == 'tf_core']
    return found


def core_back_edges(found: list[tuple[str, str, str]]) -> list[str]:
    """'file (part) imports module (part)' for every import inside tf_core that does not
    point down CORE_LAYERS (a part with no layer may import none, nor be imported)."""
    rank = {p: i for i, layer in enumerate(CORE_LAYERS) for p in layer}
    return sorted({f'{file} ({part}) imports {module} ({core_part(module)})'
                   for file, part, module in found
                   if core_part(module) != part
                   and rank.get(core_part(module), len(CORE_LAYERS)) >= rank.get(part, -1)})


def declared(package: str) -> set[str]:
    xml = (SRC / package / 'package.xml').read_text()
    return set(re.findall(r'<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>', xml))


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_no_import_points_up_the_layers(package):
    assert back_edges(package, imports(SRC / package / package)) == []


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_package_xml_declares_exactly_the_ros_packages_imported(package):
    used = {m for m in set(imports(SRC / package / package)) | launched(package)
            if is_ros_package(m)} - {package}
    listed = {d for d in declared(package) if is_ros_package(d)}
    assert listed == used, f'{package}/package.xml: missing {sorted(used - listed)}, ' \
                           f'not imported {sorted(listed - used)}'


def test_a_back_edge_is_found(tmp_path):
    pkg = tmp_path / 'tf_core'
    pkg.mkdir()
    (pkg / 'ok.py').write_text('import numpy\nfrom . import ok\n')
    (pkg / 'bad.py').write_text('def f():\n    from tf_metrics import bag_io\n')
    assert back_edges('tf_core', imports(pkg)) == ['tf_core/bad.py imports tf_metrics']


def test_tf_core_parts_import_only_the_layers_below():
    assert core_back_edges(core_imports(SRC / 'tf_core' / 'tf_core')) == []


def test_every_tf_core_part_has_a_layer():
    core = SRC / 'tf_core' / 'tf_core'
    parts = {p.stem for p in core.glob('*.py')} | {p.name for p in core.iterdir()
                                                   if p.is_dir() and p.name != '__pycache__'}
    listed = {p for layer in CORE_LAYERS for p in layer}
    assert parts - {'__init__'} == listed


def test_an_upward_import_inside_tf_core_is_named(tmp_path):
    core = tmp_path / 'tf_core'
    for d in ('road', 'model', 'sim'):
        (core / d).mkdir(parents=True)
        (core / d / '__init__.py').write_text('')
    (core / 'road' / 'ring.py').write_text('from ..params import Road\n'
                                           'def f():\n    from ..model import kernel\n')
    (core / 'model' / 'kernel.py').write_text('from . import forces\nfrom ..road.ring import f\n')
    (core / 'sim' / 'engine.py').write_text('from tf_core.sim import record\n'
                                            'from tf_core.model.kernel import run\n')
    assert core_back_edges(core_imports(core)) == [
        'tf_core/road/ring.py (road) imports tf_core.model (model)']

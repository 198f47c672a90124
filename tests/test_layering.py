"""The packages form layers: imports only go down, and each package.xml declares exactly the
ROS packages its Python code imports.

    tf_core (the model, pure numpy)  <-  tf_common (plumbing)  <-  tf_world, tf_vehicle,
    tf_metrics (nodes and tools)

tf_core imports no other tf_ package and no ROS package; tf_common none of the node
packages; tf_vehicle and tf_metrics nothing of tf_world, which imports neither of them.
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


def is_ros_package(name: str) -> bool:
    """The imports a package.xml must declare: ROS packages (not pip/system modules)."""
    return (name.startswith('tf_') or name in ('rclpy', 'rcl_interfaces', 'builtin_interfaces')
            or name.endswith('_msgs'))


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


def declared(package: str) -> set[str]:
    xml = (SRC / package / 'package.xml').read_text()
    return set(re.findall(r'<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>', xml))


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_no_import_points_up_the_layers(package):
    assert back_edges(package, imports(SRC / package / package)) == []


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_package_xml_declares_exactly_the_ros_packages_imported(package):
    used = {m for m in imports(SRC / package / package) if is_ros_package(m)} - {package}
    listed = {d for d in declared(package) if is_ros_package(d)}
    assert listed == used, f'{package}/package.xml: missing {sorted(used - listed)}, ' \
                           f'not imported {sorted(listed - used)}'


def test_a_back_edge_is_found(tmp_path):
    pkg = tmp_path / 'tf_core'
    pkg.mkdir()
    (pkg / 'ok.py').write_text('import numpy\nfrom . import ok\n')
    (pkg / 'bad.py').write_text('def f():\n    from tf_metrics import bag_io\n')
    assert back_edges('tf_core', imports(pkg)) == ['tf_core/bad.py imports tf_metrics']

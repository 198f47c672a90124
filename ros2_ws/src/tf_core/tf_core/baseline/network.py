"""The ring as a SUMO network: plain XML (nodes, edges) written here, built by netconvert.

Two nodes sit on opposite sides of a circle of circumference L; two edges, ``a`` from
x = 0 to L/2 and ``b`` from L/2 to L, follow the half circles. Their lengths are set to
exactly L/2 (netconvert would otherwise shorten them by the junction shapes), and the
network has no internal junction lanes, so a vehicle leaves ``a`` at x = L/2 straight onto
``b``: the ring coordinate of a vehicle is its lane position plus its edge's offset, and
the ring is L long.
"""

from __future__ import annotations

import math
import os
import subprocess
from xml.sax.saxutils import quoteattr

from .models import RingNetwork

EDGES = ('a', 'b')
# Points per half circle of the edge shapes: only the drawing uses them (lengths are set).
SHAPE_POINTS = 32


def edge_offsets(ring: RingNetwork) -> dict[str, float]:
    """Ring coordinate in m of the start of each edge."""
    return {edge: k * 0.5 * ring.length for k, edge in enumerate(EDGES)}


def plain_xml(ring: RingNetwork) -> tuple[str, str]:
    """(nodes, edges): the text of SUMO's plain-XML node and edge files of the ring."""
    radius = ring.length / (2.0 * math.pi)

    def point(angle: float) -> str:
        return f'{radius * math.cos(angle):.3f},{radius * math.sin(angle):.3f}'

    nodes = ('<nodes>\n'
             f'    <node id="n0" x="{radius:.3f}" y="0.000" type="priority"/>\n'
             f'    <node id="n1" x="{-radius:.3f}" y="0.000" type="priority"/>\n'
             '</nodes>\n')
    lines = ['<edges>']
    for k, (edge, ends) in enumerate(zip(EDGES, (('n0', 'n1'), ('n1', 'n0')))):
        arc = [point(math.pi * (k + i / SHAPE_POINTS)) for i in range(SHAPE_POINTS + 1)]
        lines.append(f'    <edge id="{edge}" from="{ends[0]}" to="{ends[1]}" '
                     f'numLanes="{ring.lanes}" width="{ring.lane_width:.4f}" '
                     f'speed="{ring.speed_limit:.4f}" length="{0.5 * ring.length:.4f}" '
                     f'shape={quoteattr(" ".join(arc))}/>')
    lines.append('</edges>\n')
    return nodes, '\n'.join(lines)


def build_network(ring: RingNetwork, folder: str, netconvert: str) -> str:
    """Write the plain XML into ``folder``, run netconvert on it; the .net.xml path.

    Raises RuntimeError with netconvert's own message when it fails.
    """
    nodes, edges = plain_xml(ring)
    paths = {name: os.path.join(folder, f'ring.{name}.xml') for name in ('nod', 'edg', 'net')}
    for name, text in (('nod', nodes), ('edg', edges)):
        with open(paths[name], 'w') as fh:
            fh.write(text)
    cmd = [netconvert, '--node-files', paths['nod'], '--edge-files', paths['edg'],
           '--output-file', paths['net'], '--no-internal-links', 'true',
           '--no-turnarounds', 'true', '--offset.disable-normalization', 'true',
           '--no-warnings', 'true']
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f'netconvert failed ({done.returncode}): '
                           f'{(done.stderr or done.stdout).strip()}')
    return paths['net']

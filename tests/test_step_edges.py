"""tools/step_edges.py (the STEP reader the Koch's shapes were fitted with) on a small hand-made
file: a line, a quarter arc and its other three quarters, and an assembly placing one part.
At the top of tests/: it reads tools/, which the installed wheel's test run has not."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

TOOL = Path(__file__).resolve().parents[1] / "tools" / "step_edges.py"
spec = importlib.util.spec_from_file_location("armctl_step_edges", TOOL)
se = importlib.util.module_from_spec(spec)
spec.loader.exec_module(se)

STEP = """ISO-10303-21;
HEADER;
ENDSEC;
DATA;
#1 = CARTESIAN_POINT ( 'NONE', ( 0.0, 0.0, 0.0 ) ) ;
#2 = CARTESIAN_POINT ( 'NONE', ( 10.0, 0.0, 0.0 ) ) ;
#3 = VERTEX_POINT ( 'NONE', #1 ) ;
#4 = VERTEX_POINT ( 'NONE', #2 ) ;
#5 = DIRECTION ( 'NONE', ( 1.0, 0.0, 0.0 ) ) ;
#6 = VECTOR ( 'NONE', #5, 1000.0 ) ;
#7 = LINE ( 'NONE', #1, #6 ) ;
#8 = EDGE_CURVE ( 'NONE', #3, #4, #7, .T. ) ;
#9 = CARTESIAN_POINT ( 'NONE', ( 5.0, 0.0, 2.0 ) ) ;
#10 = CARTESIAN_POINT ( 'NONE', ( 0.0, 5.0, 2.0 ) ) ;
#11 = VERTEX_POINT ( 'NONE', #9 ) ;
#12 = VERTEX_POINT ( 'NONE', #10 ) ;
#13 = CARTESIAN_POINT ( 'NONE', ( 0.0, 0.0, 2.0 ) ) ;
#14 = DIRECTION ( 'NONE', ( 0.0, 0.0, 1.0 ) ) ;
#15 = DIRECTION ( 'NONE', ( 1.0, 0.0, 0.0 ) ) ;
#16 = AXIS2_PLACEMENT_3D ( 'NONE', #13, #14, #15 ) ;
#17 = CIRCLE ( 'NONE', #16, 5.000000000000000000 ) ;
#18 = EDGE_CURVE ( 'NONE', #11, #12, #17, .T. ) ;
#19 = EDGE_CURVE ( 'NONE', #11, #12, #17, .F. ) ;
#20 = SHAPE_REPRESENTATION ( 'Arm', ( #23 ), #99 ) ;
#21 = SHAPE_REPRESENTATION ( 'Part', ( #24 ), #99 ) ;
#22 = ITEM_DEFINED_TRANSFORMATION ( 'NONE', 'NONE', #23, #24 ) ;
#23 = AXIS2_PLACEMENT_3D ( 'NONE', #25, #14, #26 ) ;
#24 = AXIS2_PLACEMENT_3D ( 'NONE', #1, #14, #15 ) ;
#25 = CARTESIAN_POINT ( 'NONE', ( 1.0, 2.0, 3.0 ) ) ;
#26 = DIRECTION ( 'NONE', ( 0.0, 1.0, 0.0 ) ) ;
#27 =( REPRESENTATION_RELATIONSHIP ('NONE','NONE', #20, #21 ) \
REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION ( #22 )SHAPE_REPRESENTATION_RELATIONSHIP( ) );
ENDSEC;
END-ISO-10303-21;
"""


def _angles(p: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(p[:, 1], p[:, 0])) % 360


def test_edges_lines_and_arcs_in_their_sense():
    line, quarter, rest = se.edge_polylines(se.entities(STEP))
    assert np.allclose(line, [[0, 0, 0], [10, 0, 0]])
    for arc in (quarter, rest):
        assert np.allclose(np.linalg.norm(arc[:, :2], axis=1), 5.0)
        assert np.allclose(arc[:, 2], 2.0)
    assert _angles(quarter).max() <= 90 + 1e-9            # .T.: from (5, 0) on to (0, 5)
    a = _angles(rest[1:-1])
    assert a.min() > 90 and a.max() < 360 and np.ptp(a) > 260   # .F.: the long way round


def test_the_assembly_places_its_part_and_the_rings_give_the_axis():
    E = se.entities(STEP)
    [(name, T)] = se.assembly(E).values()
    assert name == "Part"
    assert np.allclose(T[:3, 3], [1, 2, 3]) and np.allclose(T[:3, 0], [0, 1, 0])
    point, direction = se.main_axis(E)
    assert np.allclose(point, 0) and np.allclose(direction, [0, 0, 1])


def test_segments_are_cut_at_a_plane():
    tri = se.segments([np.array([[0.0, 0, 0], [10, 0, 0], [10, 10, 0]])])
    assert tri.shape == (2, 3, 3)
    cut = se.clip(tri, [((1.0, 0.0, 0.0), 4.0)])      # keep x <= 4
    assert np.allclose(cut, [[[0, 0, 0], [4, 0, 0], [4, 0, 0]]])

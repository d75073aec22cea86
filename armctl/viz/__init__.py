"""Pictures of an arm: pose, workspace, recorded motion, IK answers (matplotlib, headless).

Public functions (each returns a matplotlib Figure; write it with :func:`save`)::

    draw_pose(chain, q, ...)                 # armctl plot
    draw_workspace(sample_workspace(chain))  # armctl workspace
    draw_teach(recording, chain)             # armctl teach plot
    draw_ik(chain, target, result, path)     # armctl ik --plot

Everything is in SI: metres, radians; 3D views in the chain's base frame. matplotlib is
the ``[plot]`` extra: it is imported only when a drawing function is first used, so
``import armctl.viz`` and the numpy helpers (:func:`sample_workspace`,
:class:`BatchFK`) work without it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from armctl.viz.batch_fk import BatchFK
from armctl.viz.geometry import approach_pitch, arm_pose, limit_status, to_arm_plane
from armctl.viz.sampling import Workspace, sample_workspace

if TYPE_CHECKING:  # what the lazy table gives, for the type checker (one name, one module)
    # (each "as" itself: a re-export, though the lazy table serves it)
    from armctl.viz.ik import draw_ik as draw_ik
    from armctl.viz.pose import draw_pose as draw_pose
    from armctl.viz.render import new_figure as new_figure
    from armctl.viz.render import save as save
    from armctl.viz.teach import draw_teach as draw_teach
    from armctl.viz.workspace import draw_workspace as draw_workspace

_LAZY = {
    "draw_pose": "armctl.viz.pose",
    "draw_workspace": "armctl.viz.workspace",
    "draw_teach": "armctl.viz.teach",
    "draw_ik": "armctl.viz.ik",
    "save": "armctl.viz.render",
    "new_figure": "armctl.viz.render",
}

__all__ = [
    "BatchFK",
    "Workspace",
    "approach_pitch",
    "arm_pose",
    "draw_ik",
    "draw_pose",
    "draw_teach",
    "draw_workspace",
    "limit_status",
    "sample_workspace",
    "save",
    "to_arm_plane",
]


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'armctl.viz' has no attribute {name!r}")
    from armctl.viz.render import require_matplotlib

    require_matplotlib()
    return getattr(importlib.import_module(module), name)

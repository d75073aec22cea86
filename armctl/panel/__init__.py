"""``armctl panel``: the arm in the browser (the ``[viz]`` extra: viser).

* :mod:`armctl.panel.app` — open the arm, the loop and the page (:func:`open_panel`);
* :mod:`armctl.panel.driver` — page requests → the jog's intents, one driving page at a time;
* :mod:`armctl.panel.inputs` — what a page may send (checked, dropped and counted otherwise);
* :mod:`armctl.panel.page` — the viser page: 3D arm, tool handle, controls, status;
* :mod:`armctl.panel.calibration` — the calibration sweep; :mod:`armctl.panel.recording` —
  record by hand and play back.

Dragging goes through the jog (:mod:`armctl.jog`): IK from the last goal, the one safety
policy, the rate limits and the deadman, on the jog's fixed-rate loop thread.
"""

from armctl.panel.app import Panel, open_panel

__all__ = ["Panel", "open_panel"]

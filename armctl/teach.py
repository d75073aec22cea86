"""Old name of :mod:`armctl.teach_files` (recording and keyframe sequence file formats),
kept so that ``from armctl.teach import load_recording`` goes on working."""

from armctl.teach_files import *  # noqa: F403  (re-exported)

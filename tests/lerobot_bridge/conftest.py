"""The LeRobot plugins live in integrations/lerobot/ as their own distributions; their logic
is importable without LeRobot, so the normal suite tests it from the source folders."""

from __future__ import annotations

import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2] / "integrations" / "lerobot"
for dist in ("lerobot_robot_armctl", "lerobot_teleoperator_armctl"):
    path = str(_ROOT / dist)
    if path not in sys.path:
        sys.path.insert(0, path)

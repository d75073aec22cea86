"""The one interface of an arm, local or served: what :class:`~armctl.arm.Arm` and
:class:`~armctl.remote.client.RemoteArm` both offer, with the same arguments, defaults,
results and exceptions.

Code that drives "an arm" (the jog, leader-follower, a script) takes an :class:`ArmLike`
and works with either. ``tests/test_armlike.py`` compares every public method and property
of both classes with this protocol (names, parameters, defaults, return annotations) and
fails on drift; the type checker (``python3 -m mypy``) checks at the bottom of this module
that each class, and each of its results, is what the protocol says (types, overloads:
``move_joints(q, wait=False)`` is a running move on all three, ``wait=True`` the stats).
A result that cannot be the same object on both sides (a plan holds live trajectories on
the server; a running move is a thread there) is described by a protocol of its own here
(:class:`PlanLike`, :class:`MoveLike`, :class:`SceneLike`), which the local and the remote
class both fill.

Units: SI (m, rad, s); poses 4x4 in the world frame unless named otherwise.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Literal, Protocol, TypeAlias, TypeVar, overload, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike
    from typing_extensions import Self

    from armctl.arm import ArmState
    from armctl.config_types import ArmConfig, Obstacle
    from armctl.kinematics.chain import Chain
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.motion.executor import MotionStats, TickResult
    from armctl.motion.plan import PlanChange
    from armctl.motion.safety import CollisionGuard
    from armctl.motion.teach_ops import FollowStatus
    from armctl.teach_files import KeyframeSequence, Recording

# A recording or a keyframe sequence: loaded, or the path of its file (a served arm reads
# the file here and sends its text, so a loaded one needs the path it was loaded from).
RecordingSource: TypeAlias = "Recording | str | os.PathLike[str]"
SequenceSource: TypeAlias = "KeyframeSequence | str | os.PathLike[str]"

# what a running move's wait returns: MotionStats for a move, the goal (SI) for the gripper
T_co = TypeVar("T_co", covariant=True)

# Public names of Arm that are not part of the interface, and why (the test reads this).
LOCAL_ONLY = {
    "open": "makes a local Arm (a served arm is reached with Arm.remote)",
    "remote": "makes a RemoteArm",
    "plan_line": "returns a live trajectory object of the motion layer, not data "
                 "(plan_move_to(..., path='line') is the interface's straight line)",
    "bus": "the local servo bus (read-only accessor, diagnostics); a served arm's bus is "
           "the server's",
    "driver": "the local joint-level view of the bus (read-only accessor)",
    "executor": "the local control loop (read-only accessor); a served arm's runs on "
                "the server",
}
# Public names of RemoteArm beyond the interface: the link's own.
REMOTE_ONLY = ("last_state", "list_arms", "stream_pose")


@runtime_checkable
class PlanLike(Protocol):
    """A checked plan (:meth:`ArmLike.plan_move_joints` and the other ``plan_*``):
    ``end`` the joints held when it is done (rad/m), ``duration`` its planned time (s),
    ``changes`` what the planner changed of what was asked, ``warnings``."""

    end: np.ndarray
    warnings: list[str]

    @property
    def changes(self) -> tuple[PlanChange, ...]: ...

    @property
    def duration(self) -> float: ...


@runtime_checkable
class MoveLike(Protocol[T_co]):
    """A move running in the background (``wait=False``); ``wait`` returns what the
    blocking call returns (MotionStats for a move, the goal for the gripper)."""

    @property
    def done(self) -> bool: ...

    @property
    def cancelled(self) -> bool: ...

    def cancel(self) -> None: ...

    def wait(self, timeout: float | None = None) -> T_co: ...


@runtime_checkable
class GuardedScene(Protocol):
    """What advisory checks (a jog's) read of a scene: a collision guard here over its
    obstacles (None: the arm declares no link shapes, nothing is checked)."""

    @property
    def guard(self) -> CollisionGuard | None: ...


class SceneLike(GuardedScene, Protocol):
    """The obstacles around the arm (base frame, m) that every plan and tick keeps clear of."""

    @property
    def obstacles(self) -> tuple[Obstacle, ...]: ...

    @property
    def active(self) -> bool: ...

    def add_box(self, name: str, size: Sequence[float], center: Sequence[float],
                rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None: ...

    def add_cylinder(self, name: str, radius: float, length: float, center: Sequence[float],
                     rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None: ...

    def add_sphere(self, name: str, radius: float, center: Sequence[float]) -> None: ...

    def remove(self, name: str) -> None: ...

    def clear(self) -> None: ...


@runtime_checkable
class ArmLike(Protocol):
    """An arm with the Arm's API (see module doc); every method as on :class:`armctl.arm.Arm`."""

    cfg: ArmConfig
    chain: Chain
    ik_chain: Chain  # the chain with the soft limits: what IK solves on
    names: tuple[str, ...]
    types: tuple[str, ...]
    soft_lower: np.ndarray
    soft_upper: np.ndarray
    port: str
    on_exit: str
    warnings: list[str]

    # -- life
    def __enter__(self) -> Self: ...

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None: ...

    def close(self, policy: str | None = None) -> str: ...

    def run_exit_policy(self, abort: threading.Event | None = None, *,
                        policy: str | None = None) -> str: ...

    # -- reading
    @property
    def dof(self) -> int: ...

    @property
    def closed(self) -> bool: ...

    @property
    def simulated(self) -> bool: ...

    @property
    def moving(self) -> bool: ...

    @property
    def torque_enabled(self) -> bool: ...

    @property
    def scene(self) -> SceneLike: ...

    @property
    def on_tick(self) -> Callable[[TickResult], None] | None: ...

    @on_tick.setter
    def on_tick(self, callback: Callable[[TickResult], None] | None) -> None: ...

    def joints(self) -> np.ndarray: ...

    def read_gripper(self) -> float | None: ...

    def fk(self, q: Sequence[float] | np.ndarray) -> np.ndarray: ...

    def pose(self) -> np.ndarray: ...

    def pose_at_goal(self) -> np.ndarray: ...

    def state(self) -> ArmState: ...

    def solve(self, target: IKTargetLike, seed: np.ndarray | None = None) -> np.ndarray: ...

    def snap_to_ticks(self, q: np.ndarray, Tw: np.ndarray, *, rotation: bool = False
                      ) -> np.ndarray: ...

    def is_raised(self, q: np.ndarray | None = None) -> bool: ...

    # -- planning (reads only) and executing
    def plan_move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                         duration: float | None = None, *, profile: str = "minjerk"
                         ) -> PlanLike: ...

    def plan_go(self, name: str, speed: float | None = None) -> PlanLike: ...

    def plan_move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                     pitch: float | None = None, axis: Sequence[float] | None = None,
                     frame: str = "base", path: str = "joint",
                     speed: float | None = None) -> PlanLike: ...

    def plan_move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = None, *,
                         pitch: ArrayLike | None = None, frame: str = "base",
                         speed: float | None = None) -> PlanLike: ...

    def plan_move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                           drpy: Sequence[float] | None = None, *, frame: str = "base",
                           path: str = "line", speed: float | None = None) -> PlanLike: ...

    def plan_sequence(self, sequence: SequenceSource, *, speed: float | None = None
                      ) -> PlanLike: ...

    def plan_play(self, recording: RecordingSource, speed: float = 1.0, *, on_limit: str = "slow",
                  approach_speed: float = 0.25) -> PlanLike: ...

    def plan_follow(self, leader: ArmLike, *, duration: float | None = None,
                    approach_speed: float = 0.25, mapping: str = "auto") -> PlanLike: ...

    def plan_gripper(self, fraction: float | None = None, *, width: float | None = None,
                     speed: float | None = None) -> PlanLike: ...

    @overload
    def execute(self, plan: PlanLike, wait: Literal[True] = ..., *,
                on_step: Callable[[str], None] | None = ...) -> MotionStats: ...

    @overload
    def execute(self, plan: PlanLike, wait: Literal[False], *,
                on_step: Callable[[str], None] | None = ...) -> MoveLike[MotionStats]: ...

    @overload
    def execute(self, plan: PlanLike, wait: bool = ..., *,
                on_step: Callable[[str], None] | None = ...
                ) -> MotionStats | MoveLike[MotionStats]: ...

    def execute(self, plan: PlanLike, wait: bool = True, *,
                on_step: Callable[[str], None] | None = None
                ) -> MotionStats | MoveLike[MotionStats]: ...

    # -- moving
    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., wait: Literal[True] = ..., *,
                    profile: str = ...) -> MotionStats: ...

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., *, wait: Literal[False],
                    profile: str = ...) -> MoveLike[MotionStats]: ...

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., wait: bool = ..., *,
                    profile: str = ...) -> MotionStats | MoveLike[MotionStats]: ...

    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                    duration: float | None = None, wait: bool = True, *,
                    profile: str = "minjerk") -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def go(self, name: str, speed: float | None = ..., wait: Literal[True] = ...
           ) -> MotionStats: ...

    @overload
    def go(self, name: str, speed: float | None = ..., *, wait: Literal[False]
           ) -> MoveLike[MotionStats]: ...

    @overload
    def go(self, name: str, speed: float | None = ..., wait: bool = ...
           ) -> MotionStats | MoveLike[MotionStats]: ...

    def go(self, name: str, speed: float | None = None, wait: bool = True
           ) -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def home(self, speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def home(self, speed: float | None = ..., *, wait: Literal[False]
             ) -> MoveLike[MotionStats]: ...

    @overload
    def home(self, speed: float | None = ..., wait: bool = ...
             ) -> MotionStats | MoveLike[MotionStats]: ...

    def home(self, speed: float | None = None, wait: bool = True
             ) -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def park(self, speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def park(self, speed: float | None = ..., *, wait: Literal[False]
             ) -> MoveLike[MotionStats]: ...

    @overload
    def park(self, speed: float | None = ..., wait: bool = ...
             ) -> MotionStats | MoveLike[MotionStats]: ...

    def park(self, speed: float | None = None, wait: bool = True
             ) -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: Literal[False]) -> MoveLike[MotionStats]: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: bool = ...) -> MotionStats | MoveLike[MotionStats]: ...

    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                pitch: float | None = None, axis: Sequence[float] | None = None,
                frame: str = "base", path: str = "joint", speed: float | None = None,
                wait: bool = True) -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: Literal[False]) -> MoveLike[MotionStats]: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: bool = ...) -> MotionStats | MoveLike[MotionStats]: ...

    def move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                      drpy: Sequence[float] | None = None, *, frame: str = "base",
                      path: str = "line", speed: float | None = None,
                      wait: bool = True) -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: Literal[False]
                    ) -> MoveLike[MotionStats]: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: bool = ...
                    ) -> MotionStats | MoveLike[MotionStats]: ...

    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = None, *,
                    pitch: ArrayLike | None = None, frame: str = "base",
                    speed: float | None = None, wait: bool = True
                    ) -> MotionStats | MoveLike[MotionStats]: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: Literal[True] = ..., speed: float | None = ...) -> float: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: Literal[False], speed: float | None = ...) -> MoveLike[float | None]: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: bool = ..., speed: float | None = ...
                ) -> float | MoveLike[float | None]: ...

    def gripper(self, fraction: float | None = None, *, width: float | None = None,
                wait: bool = True, speed: float | None = None
                ) -> float | MoveLike[float | None]: ...

    def stop(self) -> None: ...

    def torque(self, on: bool, *, force: bool = False) -> None: ...

    def recover(self) -> dict[int, str]: ...

    def stream_goal(self, q: Sequence[float] | np.ndarray, *, speed: float = 1.0,
                    gripper: float | None = None) -> TickResult: ...

    # -- teach, follow, run
    def record(self, path: str | Path, *, rate_hz: float = 50.0,
               duration: float | None = None, stop: threading.Event | None = None,
               on_sample: Callable[[int, float, np.ndarray], None] | None = None,
               force: bool = False) -> Recording: ...

    def play(self, recording: RecordingSource, speed: float = 1.0, *, on_limit: str = "slow",
             approach_speed: float = 0.25) -> MotionStats: ...

    def follow(self, leader: ArmLike, *, duration: float | None = None,
               stop: threading.Event | None = None, approach_speed: float = 0.25,
               on_status: Callable[[FollowStatus], None] | None = None,
               mapping: str = "auto") -> FollowStatus: ...

    def run_sequence(self, sequence: SequenceSource, *, speed: float | None = None,
                     on_step: Callable[[str], None] | None = None) -> list[str]: ...


if TYPE_CHECKING:  # pragma: no cover
    # The type checker's half of the conformance (tests/test_armlike.py compares the text):
    # each side, and each of its results, is what the interface says, or `python3 -m mypy`
    # fails here naming the member that differs. Never run.
    from typing_extensions import assert_type

    from armctl.arm import Arm
    from armctl.motion.handle import MoveHandle
    from armctl.motion.plan import Plan
    from armctl.motion.safety import Scene
    from armctl.remote.client import RemoteArm, RemoteMoveHandle, RemotePlan, RemoteScene

    def _local(arm: Arm) -> ArmLike:
        return arm

    def _remote(arm: RemoteArm) -> ArmLike:
        return arm

    def _local_results(plan: Plan, move: MoveHandle[MotionStats], scene: Scene
                       ) -> tuple[PlanLike, MoveLike[MotionStats], SceneLike]:
        return plan, move, scene

    def _remote_results(plan: RemotePlan, move: RemoteMoveHandle[MotionStats],
                        scene: RemoteScene) -> tuple[PlanLike, MoveLike[MotionStats], SceneLike]:
        return plan, move, scene


    # The same overloads on the interface (a), the Arm (b) and the RemoteArm (c): wait=True
    # (the default) gives the result, wait=False each side's running move, a bool either.
    _Stats: TypeAlias = "tuple[MotionStats, MotionStats, MotionStats]"
    _Moves: TypeAlias = ("tuple[MoveLike[MotionStats], MoveHandle[MotionStats], "
                         "RemoteMoveHandle[MotionStats]]")
    _Either: TypeAlias = ("tuple[MotionStats | MoveLike[MotionStats], MotionStats | "
                          "MoveHandle[MotionStats], MotionStats | RemoteMoveHandle[MotionStats]]")
    _Goals: TypeAlias = "tuple[float, float, float]"
    _Grips: TypeAlias = ("tuple[MoveLike[float | None], MoveHandle[float | None], "
                         "RemoteMoveHandle[float | None]]")
    _EitherGrip: TypeAlias = ("tuple[float | MoveLike[float | None], float | MoveHandle[float | "
                              "None], float | RemoteMoveHandle[float | None]]")

    def _waits(a: ArmLike, b: Arm, c: RemoteArm, plan: PlanLike, q: np.ndarray, p: list[float],
               flag: bool) -> None:
        assert_type((a.execute(plan), b.execute(plan), c.execute(plan)), _Stats)
        assert_type((a.execute(plan, wait=False), b.execute(plan, wait=False),
                     c.execute(plan, wait=False)), _Moves)
        assert_type((a.execute(plan, wait=flag), b.execute(plan, wait=flag),
                     c.execute(plan, wait=flag)), _Either)
        assert_type((a.move_joints(q), b.move_joints(q), c.move_joints(q)), _Stats)
        assert_type((a.move_joints(q, wait=False), b.move_joints(q, wait=False),
                     c.move_joints(q, wait=False)), _Moves)
        assert_type((a.move_joints(q, wait=flag), b.move_joints(q, wait=flag),
                     c.move_joints(q, wait=flag)), _Either)
        assert_type((a.go("home"), b.go("home"), c.go("home")), _Stats)
        assert_type((a.go("home", wait=False), b.go("home", wait=False),
                     c.go("home", wait=False)), _Moves)
        assert_type((a.go("home", wait=flag), b.go("home", wait=flag),
                     c.go("home", wait=flag)), _Either)
        assert_type((a.home(), b.home(), c.home()), _Stats)
        assert_type((a.home(wait=False), b.home(wait=False), c.home(wait=False)), _Moves)
        assert_type((a.home(wait=flag), b.home(wait=flag), c.home(wait=flag)), _Either)
        assert_type((a.park(), b.park(), c.park()), _Stats)
        assert_type((a.park(wait=False), b.park(wait=False), c.park(wait=False)), _Moves)
        assert_type((a.park(wait=flag), b.park(wait=flag), c.park(wait=flag)), _Either)
        assert_type((a.move_to(p), b.move_to(p), c.move_to(p)), _Stats)
        assert_type((a.move_to(p, wait=False), b.move_to(p, wait=False),
                     c.move_to(p, wait=False)), _Moves)
        assert_type((a.move_to(p, wait=flag), b.move_to(p, wait=flag),
                     c.move_to(p, wait=flag)), _Either)
        assert_type((a.move_relative(p), b.move_relative(p), c.move_relative(p)), _Stats)
        assert_type((a.move_relative(p, wait=False), b.move_relative(p, wait=False),
                     c.move_relative(p, wait=False)), _Moves)
        assert_type((a.move_relative(p, wait=flag), b.move_relative(p, wait=flag),
                     c.move_relative(p, wait=flag)), _Either)
        assert_type((a.move_spline([p]), b.move_spline([p]), c.move_spline([p])), _Stats)
        assert_type((a.move_spline([p], wait=False), b.move_spline([p], wait=False),
                     c.move_spline([p], wait=False)), _Moves)
        assert_type((a.move_spline([p], wait=flag), b.move_spline([p], wait=flag),
                     c.move_spline([p], wait=flag)), _Either)
        assert_type((a.gripper(0.5), b.gripper(0.5), c.gripper(0.5)), _Goals)
        assert_type((a.gripper(0.5, wait=False), b.gripper(0.5, wait=False),
                     c.gripper(0.5, wait=False)), _Grips)
        assert_type((a.gripper(0.5, wait=flag), b.gripper(0.5, wait=flag),
                     c.gripper(0.5, wait=flag)), _EitherGrip)

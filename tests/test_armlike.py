"""One Arm interface: `Arm` and `RemoteArm` both implement `armctl.armlike.ArmLike` in full,
with the same names, parameters, defaults and return annotations; the results that cannot be
one class on both sides (plan, running move, scene) fill one protocol each. A method added to
one side only, a renamed parameter or a changed default fails here."""

from __future__ import annotations

import inspect
import re
import sys
import typing

import numpy as np
import pytest

from armctl import armlike
from armctl.arm import Arm
from armctl.clock import SimClock
from armctl.errors import ArgumentError
from armctl.motion.executor import MotionStats
from armctl.motion.handle import MoveHandle
from armctl.motion.plan import Plan
from armctl.motion.safety import Scene
from armctl.remote.client import RemoteArm, RemoteMoveHandle, RemotePlan, RemoteScene

# Each side's class for a result the interface names by its protocol.
COUNTERPARTS = {"Plan": "PlanLike", "RemotePlan": "PlanLike",
                "MoveHandle": "MoveLike", "RemoteMoveHandle": "MoveLike",
                "Scene": "SceneLike", "RemoteScene": "SceneLike",
                "Arm": "Self", "RemoteArm": "Self",  # __enter__
                "T": "T_co"}  # MoveHandle[T]: what its move returns
_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9.]*")
RESULTS = [(armlike.PlanLike, Plan), (armlike.PlanLike, RemotePlan),
           (armlike.MoveLike, MoveHandle), (armlike.MoveLike, RemoteMoveHandle),
           (armlike.SceneLike, Scene), (armlike.SceneLike, RemoteScene)]


def _normal(annotation: object) -> str:
    """An annotation as text, each side's result class named by its protocol."""
    text = annotation if isinstance(annotation, str) else inspect.formatannotation(annotation)
    if text is inspect.Parameter.empty or text == "inspect._empty":
        return ""
    # whole names only, also inside brackets (MoveHandle[MotionStats] -> MoveLike[MotionStats])
    return _NAME.sub(lambda m: COUNTERPARTS.get(m.group(), m.group()), text)


def _shape(fn: object) -> list[tuple[str, str, str, str]] | str:
    """A callable's parameters (name, kind, default, annotation) and return annotation."""
    sig = inspect.signature(fn)  # type: ignore[arg-type]
    params = [(p.name, str(p.kind), repr(p.default), _normal(p.annotation))
              for p in sig.parameters.values()]
    return [*params, ("->", "", "", _normal(sig.return_annotation))]


def _overloads(fn: object) -> list[list[tuple[str, str, str, str]] | str]:
    """The shapes of a method's ``@overload`` variants, in order (Python 3.11+ keeps them;
    3.10 has no registry: [] on both sides)."""
    get = getattr(typing, "get_overloads", None)
    return [] if get is None or not callable(fn) else [_shape(o) for o in get(fn)]


def _members(protocol: type) -> dict[str, object]:
    """What a protocol declares: its methods and properties (data attributes apart)."""
    return {name: value for name, value in vars(protocol).items()
            if (callable(value) or isinstance(value, property))
            and (not name.startswith("_") or name in ("__enter__", "__exit__"))}


def _compare(protocol: type, cls: type) -> list[str]:
    wrong = []
    for name, declared in _members(protocol).items():
        have = inspect.getattr_static(cls, name, None)
        if have is None:
            wrong.append(f"{cls.__name__} lacks {name}")
        elif isinstance(declared, property):
            if not isinstance(have, property):
                wrong.append(f"{cls.__name__}.{name} is no property")
                continue
            if _shape(have.fget) != _shape(declared.fget):
                wrong.append(f"{cls.__name__}.{name}: {_shape(have.fget)} != "
                             f"{_shape(declared.fget)}")
            if (have.fset is None) != (declared.fset is None):
                wrong.append(f"{cls.__name__}.{name}: settable differs")
        elif _shape(have) != _shape(declared):
            wrong.append(f"{cls.__name__}.{name}:\n  has      {_shape(have)}\n  protocol "
                         f"{_shape(declared)}")
        elif _overloads(have) != _overloads(declared):  # wait=False -> a handle, ...
            wrong.append(f"{cls.__name__}.{name}'s overloads:\n  has      "
                         f"{_overloads(have)}\n  protocol {_overloads(declared)}")
    return wrong


@pytest.mark.parametrize("cls", [Arm, RemoteArm], ids=["Arm", "RemoteArm"])
def test_both_arms_implement_the_interface_with_the_same_signatures(cls) -> None:
    assert not _compare(armlike.ArmLike, cls), "\n".join(_compare(armlike.ArmLike, cls))


def test_no_public_name_of_either_arm_is_outside_the_interface_unnamed() -> None:
    shared = set(_members(armlike.ArmLike)) | set(armlike.ArmLike.__annotations__)
    public = {n for n in dir(Arm) if not n.startswith("_")}
    assert public - shared == set(armlike.LOCAL_ONLY), "add it to ArmLike (and RemoteArm)"
    remote = {n for n in dir(RemoteArm) if not n.startswith("_")}
    assert remote - shared == set(armlike.REMOTE_ONLY)


@pytest.mark.parametrize("protocol, cls", RESULTS, ids=[c.__name__ for _, c in RESULTS])
def test_each_side_s_results_fill_their_protocol(protocol, cls) -> None:
    assert not _compare(protocol, cls), "\n".join(_compare(protocol, cls))
    for name in getattr(protocol, "__annotations__", {}):  # data attributes
        assert name in getattr(cls, "__dataclass_fields__", {}) or hasattr(cls, name), name


def test_the_comparison_fails_on_drift() -> None:
    """A changed default, a renamed parameter and a missing method are each found."""
    class Drifted(RemoteArm):
        def stream_goal(self, q, *, speed: float = 0.5):  # type: ignore[override]
            raise NotImplementedError

        def solve(self, target, start=None):  # type: ignore[override]
            raise NotImplementedError

    Drifted.pose_at_goal = None  # type: ignore[assignment,misc]
    wrong = "\n".join(_compare(armlike.ArmLike, Drifted))
    assert "stream_goal" in wrong and "solve" in wrong and "pose_at_goal" in wrong


@pytest.mark.skipif(sys.version_info < (3, 11), reason="typing.get_overloads is 3.11+")
def test_the_comparison_fails_on_a_missing_or_different_overload() -> None:
    """One side without the ``wait`` overloads (mypy would infer a union for
    ``move_joints(q, wait=False)`` there), or with one that returns another type, is found;
    ``python3 -m mypy`` checks the same at the bottom of armctl/armlike.py (assert_type)."""
    waits = [n for n, m in _members(armlike.ArmLike).items() if _overloads(m)]
    assert {"execute", "move_joints", "go", "home", "park", "move_to", "move_relative",
            "move_spline", "gripper"} == set(waits)
    for cls in (Arm, RemoteArm):
        for name in waits:
            assert len(_overloads(getattr(cls, name))) == 3, f"{cls.__name__}.{name}"

    class Drifted(RemoteArm):
        def go(self, name: str, speed: float | None = None, wait: bool = True
               ) -> MotionStats | RemoteMoveHandle[MotionStats]:  # no overloads
            raise NotImplementedError

        @typing.overload
        def home(self, speed: float | None = ..., wait: typing.Literal[True] = ...
                 ) -> MotionStats: ...

        @typing.overload
        def home(self, speed: float | None = ..., *, wait: typing.Literal[False]
                 ) -> MotionStats: ...  # the handle's overload returns the stats

        @typing.overload
        def home(self, speed: float | None = ..., wait: bool = ...
                 ) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

        def home(self, speed: float | None = None, wait: bool = True
                 ) -> MotionStats | RemoteMoveHandle[MotionStats]:
            raise NotImplementedError

    wrong = _compare(armlike.ArmLike, Drifted)
    assert [w.split(":")[0] for w in wrong] == ["Drifted.go's overloads",
                                                "Drifted.home's overloads"], wrong


def test_the_interface_names_its_types() -> None:
    """No ``Any`` in what the interface takes or returns: plans, recordings, sequences,
    follow statuses and the context manager are named (the type checker holds them)."""
    anys = [f"{protocol.__name__}.{name}: {shape}"
            for protocol in (armlike.ArmLike, armlike.PlanLike, armlike.MoveLike,
                             armlike.SceneLike)
            for name, member in _members(protocol).items()
            for shape in [_shape(member.fget if isinstance(member, property) else member),
                          *_overloads(member)]
            if any(re.search(r"\bAny\b", annotation) for *_, annotation in shape)]
    assert not anys, "\n".join(anys)


def test_an_arm_refuses_a_plan_it_did_not_make_as_the_remote_does() -> None:
    """A plan of a served arm given to a local Arm: an ArgumentError naming it, nothing
    written (a local plan given to a served arm: tests/remote/test_armlike_remote.py)."""
    with Arm.open("so101", port="sim", clock=SimClock()) as arm:
        before = arm.joints()
        foreign = RemotePlan(1, "so101", before.copy(), 1.0)
        with pytest.raises(ArgumentError, match="made by this arm's plan_") as info:
            arm.execute(foreign)
        assert info.value.key == "plan" and "RemotePlan" in str(info.value)
        with pytest.raises(ArgumentError):
            arm.execute(foreign, wait=False)
        np.testing.assert_allclose(arm.joints(), before, atol=1e-9)  # nothing moved

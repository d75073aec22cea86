"""Errors and results cross the wire with their type, message and fields."""

from __future__ import annotations

import numpy as np
import pytest

from armctl import errors
from armctl.motion.executor import MotionStats
from armctl.remote import RemoteError, codec


def _roundtrip_error(exc: BaseException) -> BaseException:
    wire = codec.loads(codec.reply_error(exc))
    with pytest.raises(BaseException) as info:
        codec.unwrap(wire)
    return info.value


def test_armctl_errors_come_back_as_their_own_type_with_their_fields() -> None:
    cases = [
        errors.ConfigError("must be below max", path="my.toml", key="joints[2].limits"),
        errors.JointLimitError("outside", joint="elbow", value=2.0, limits=(-1.0, 1.0)),
        errors.SafetyError("below the table"),
        errors.CommError("no answer", joint="wrist", servo_id=4, register="present", tries=3),
        errors.ServoFaultError("overload", flags=["overload"], servo_id=2),
        errors.NotFoundError("missing", missing=[5, 6]),
    ]
    for exc in cases:
        back = _roundtrip_error(exc)
        assert type(back) is type(exc) and str(back) == str(exc)
        for key, value in vars(exc).items():
            got = getattr(back, key)
            assert (list(got) if isinstance(value, tuple) else got) == \
                (list(value) if isinstance(value, tuple) else value)
    assert _roundtrip_error(cases[3]).exit_code == 4


def test_an_unreachable_error_keeps_its_closest_ik_result() -> None:
    from armctl.kinematics.ik.solve import IKResult

    res = IKResult(q=np.array([0.1, 0.2]), success=False, position_error=0.05,
                   orientation_error=0.0, iterations=12, method="lm", message="too far")
    back = _roundtrip_error(errors.UnreachableError("unreachable: too far", result=res))
    assert isinstance(back, errors.UnreachableError) and isinstance(back.result, IKResult)
    np.testing.assert_allclose(back.result.q, [0.1, 0.2])
    assert back.result.position_error == 0.05 and back.result.message == "too far"


def test_a_foreign_error_is_a_remote_error_naming_its_type() -> None:
    back = _roundtrip_error(ZeroDivisionError("division by zero"))
    assert isinstance(back, RemoteError) and back.remote_type == "ZeroDivisionError"
    assert "ZeroDivisionError on the server: division by zero" in str(back)
    assert isinstance(_roundtrip_error(TypeError("bad call")), TypeError)


def test_results_come_back_as_the_same_classes() -> None:
    stats = MotionStats(ticks=3, duration=0.06, settled=True, warnings=["slow"])
    back = codec.unwrap(codec.loads(codec.reply_ok({"stats": stats, "q": np.arange(3.0)})))
    assert back["stats"] == stats
    np.testing.assert_array_equal(back["q"], [0.0, 1.0, 2.0])
    with pytest.raises(RemoteError, match="unknown type"):
        codec.loads(b'{"__dc__": "os.system"}')

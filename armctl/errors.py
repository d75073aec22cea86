"""One exception hierarchy for armctl.

Every error a user can cause or meet derives from :class:`ArmctlError`. The CLI turns
each into one line on stderr and the exit code named by its ``exit_code`` attribute:

* 1  any other armctl error
* 2  ConfigError (a config, calibration or sequence file, or a key in one), ArgumentError
  (a bad argument or command-line value), KinematicsError
* 3  UnreachableError, JointLimitError, SafetyError (a target refused)
* 4  BusError and its children (the servo bus)
* 130, 143, 129  Ctrl-C, SIGTERM, SIGHUP (:class:`EndedBySignal`, :mod:`armctl.endings`),
  after the exit policy ran

``TraceMismatchError`` is deliberately *not* an ArmctlError: it is an AssertionError, so
no retry loop or ``except BusError`` can swallow "the driver sent the wrong bytes".
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from typing import TYPE_CHECKING, TypedDict

if TYPE_CHECKING:  # pragma: no cover
    from typing_extensions import Unpack

    from armctl.kinematics.ik.diagnose import Diagnosis
    from armctl.kinematics.ik.solve import IKResult
    from armctl.motion.executor import MotionStats


class ArmctlError(Exception):
    """Base class of every error armctl raises on purpose."""

    exit_code: int = 1


class ConfigError(ArmctlError, ValueError):
    """A config, calibration or sequence file (or a CLI value) is wrong.

    The message names the file, the key path and the rule broken, e.g.
    ``configs/so101.toml: joints[2].limits: min (100 deg) must be below max (90 deg)``.
    """

    exit_code = 2

    def __init__(self, message: str, *, path: str | None = None, key: str | None = None):
        self.path = path
        self.key = key
        prefix = ""
        if path:
            prefix += f"{path}: "
        if key:
            prefix += f"{key}: "
        super().__init__(prefix + message)


class ArgumentError(ConfigError):
    """A bad argument of a call or a command-line value (a speed out of range, a name that
    is not there, a wrong number of joint values): the caller's mistake, not a file's.

    An :class:`ArmctlError` and a ``ValueError``. Its base is :class:`ConfigError` until the
    first release, so that ``except ConfigError`` written before the two were told apart
    keeps catching bad arguments; ``except ArgumentError`` catches only these, and a
    :class:`ConfigError` that is not an ArgumentError is about a file or a key in it. Exit
    code 2, as before.
    """


class KinematicsError(ArmctlError, ValueError):
    """A kinematics call got input it cannot use: a joint vector of the wrong size, a branch
    joint that does not exist, a trajectory request out of its rules.

    Also a ValueError, so code written as ``except ValueError`` keeps catching it.
    """

    exit_code = 2


class ChainError(KinematicsError):
    """A kinematic chain cannot be built: a joint, DH row, pose matrix or frame is wrong."""


class URDFError(ChainError):
    """A URDF that cannot be read as a chain; the message names the file and the element."""


class TrajectoryError(KinematicsError):
    """A trajectory cannot be planned from what was given (points, times, profile)."""


class UnknownModelError(ConfigError):
    """A servo model name or model number that the control tables do not know."""


class RegisterError(ArmctlError, ValueError):
    """An unknown register name, or a value that does not fit a register."""


class IKInputError(ArmctlError, ValueError):
    """A malformed IK request (target shape, task, seed length, weights...)."""

    exit_code = 2


class MotionRefusedError(ArmctlError):
    """A requested motion was refused before anything moved."""

    exit_code = 3


class UnreachableError(MotionRefusedError):
    """An IK target cannot be reached within the joint limits.

    ``result`` carries the closest solution found (an ``IKResult``) when there is one, and
    ``diagnosis`` why the target cannot be reached (``armctl.kinematics.ik.Diagnosis``, from the
    result unless given). Its main fields are repeated here: ``reason`` ("out_of_reach",
    "dead_zone", "joint_limit", "pitch", "orientation", "not_converged"), ``distance`` (m),
    ``joint`` (name), ``pitches`` ((min, max) rad ranges that work) and ``part``.
    """

    def __init__(self, message: str, *, result: IKResult | None = None,
                 diagnosis: Diagnosis | None = None):
        self.result = result
        self.diagnosis = diagnosis if diagnosis is not None else getattr(result, "diagnosis",
                                                                         None)
        d = self.diagnosis
        self.reason: str | None = getattr(d, "reason", None)
        self.distance: float | None = getattr(d, "distance", None)
        self.joint: str | None = getattr(d, "joint", None)
        self.pitches: tuple[float, ...] = getattr(d, "pitches", ())
        self.part: str | None = getattr(d, "part", None)
        super().__init__(message)


class JointLimitError(MotionRefusedError):
    """A joint value lies outside the joint's limits (and clamping was not allowed)."""

    def __init__(self, message: str, *, joint: str | None = None, value: float | None = None,
                 limits: tuple[float, float] | None = None):
        self.joint = joint
        self.value = value
        self.limits = limits
        super().__init__(message)


class SafetyError(MotionRefusedError):
    """A safety rule stopped or refused a motion (workspace, following error, step limit...)."""


class HeldShortError(SafetyError):
    """A motion was stopped because a safety rule held a joint's goal short of where the
    plan wanted it for longer than ``safety.settle_timeout`` (the arm holds where it is).

    ``joint`` and ``rule`` name the first such joint and the rule (``"soft_limit"``,
    ``"step_limit"``, ``"table"``, ``"base_keepout"``, ``"workspace_box"``; see
    docs/arm.md); ``stats`` is the motion's :class:`~armctl.motion.executor.MotionStats`
    (``settled`` False, ``final_errors`` and ``held`` per joint).
    """

    def __init__(self, message: str, *, joint: str | None = None, rule: str | None = None,
                 stats: MotionStats | None = None):
        self.joint = joint
        self.rule = rule
        self.stats = stats
        super().__init__(message)


class BusError(ArmctlError):
    """Base class of every servo bus failure.

    Fields name what failed so a message can say it: ``joint`` name, servo ``servo_id``,
    ``register`` name, the SDK ``result`` code in words and the number of ``tries``.
    """

    exit_code = 4

    def __init__(self, message: str, *, joint: str | None = None, servo_id: int | None = None,
                 register: str | None = None, result: str | None = None,
                 tries: int | None = None):
        self.joint = joint
        self.servo_id = servo_id
        self.register = register
        self.result = result
        self.tries = tries
        super().__init__(message)


class _BusFields(TypedDict, total=False):
    """The fields every BusError takes (see :class:`BusError`), for its subclasses' ``**kw``."""

    joint: str | None
    servo_id: int | None
    register: str | None
    result: str | None
    tries: int | None


class _FaultFields(_BusFields, total=False):
    """:class:`_BusFields` and those of a :class:`ServoFaultError`."""

    flags: list[str] | None
    faults: dict[int, list[str]] | None
    value: object


class CommError(BusError):
    """No answer, a corrupt answer, or the port failed (timeout, bad CRC, truncated)."""


class ServoFaultError(BusError):
    """A servo reported a hardware error (overload, overheating, input voltage...).

    ``flags`` lists the decoded error names; ``faults`` the flags of each servo when
    several replied with errors (a sync or bulk read: ``{id: flags}``); ``value`` what was
    read beside the flags (a faulted servo still answers with data), where it was.
    """

    def __init__(self, message: str, *, flags: list[str] | None = None,
                 faults: dict[int, list[str]] | None = None, value: object = None,
                 **kw: Unpack[_BusFields]):
        self.flags = list(flags or [])
        self.faults = dict(faults or {})
        self.value = value
        super().__init__(message, **kw)


class IdClashError(ServoFaultError):
    """Status packets that cannot all be the asked servos' own: two answers carrying one
    id, or an answer out of its turn (two servos share an id, or one answers with
    another's). No data of such an exchange is used; a fault, so motion stops.

    ``ids`` lists the ids claimed twice or out of turn.
    """

    def __init__(self, message: str, *, ids: list[int] | None = None,
                 **kw: Unpack[_FaultFields]):
        self.ids = sorted(set(ids or []))
        kw.setdefault("flags", ["id_clash"])
        super().__init__(message, **kw)


class NotFoundError(BusError):
    """Configured servos did not answer a ping (``missing`` lists their ids)."""

    def __init__(self, message: str, *, missing: list[int] | None = None,
                 **kw: Unpack[_BusFields]):
        self.missing = list(missing or [])
        super().__init__(message, **kw)


class PortBusyError(BusError):
    """Another process already owns this port (one writer per port)."""


class ControlError(ArmctlError, ValueError):
    """A command on the simulator's control channel (``armctl sim serve --control``) that
    cannot be done (the reply says why)."""

    exit_code = 2


class DroppedMessage(ConfigError):
    """A message a served arm's link refused at the door (too big, not JSON, the wrong shape,
    not finite): dropped and counted, never acted on; a query gets it back as its error."""


class PageInputError(ArmctlError, ValueError):
    """A message from the browser panel's page that cannot be a command (not a number, NaN,
    the wrong length, out of range): dropped and counted, never sent (the page says why)."""

    exit_code = 2


class MotionTimeoutError(ArmctlError, TimeoutError):
    """``MoveHandle.wait(timeout)`` ran out of time: the motion is still running."""


class RemoteError(ArmctlError):
    """An error on the server that is not one of armctl's own types (``remote_type`` names
    it), or a protocol mismatch between client and server."""

    def __init__(self, message: str, *, remote_type: str | None = None):
        self.remote_type = remote_type
        super().__init__(message)


class LinkLostError(RemoteError):
    """The served arm did not answer within the client's timeout: the server stopped, the
    network is down, or the credentials are wrong. The client never waits longer."""

    exit_code = 4


class PhysicsError(ArmctlError):
    """The physics world of the simulator cannot be built (MuJoCo missing, a model MuJoCo
    refuses) or could not go on; the message says why and what to do."""


class TraceMismatchError(AssertionError):
    """A replayed trace saw bytes it did not expect (or exchanges were left unplayed).

    An AssertionError on purpose: never a BusError, so no retry or error handler treats
    "the driver sent the wrong bytes" as "the bus answered badly".
    """


class EndedBySignal(SystemExit):
    """SIGTERM or SIGHUP ending the program (:mod:`armctl.endings`): a ``SystemExit`` whose
    code is 128 + ``signum`` (143, 129), so ``with`` blocks and ``finally`` clauses unwind and
    the exit policy runs. Not an ArmctlError: nothing should catch it as an error."""

    def __init__(self, signum: int) -> None:
        super().__init__(self.code_of(signum))
        self.signum = int(signum)

    @staticmethod
    def code_of(signum: int) -> int:
        """The exit code of a program ended by ``signum``: 128 + its number, as shells say."""
        return 128 + int(signum)


@contextlib.contextmanager
def best_effort(what: str, log: logging.Logger, why: str) -> Iterator[None]:
    """Run a clean-up step that must not hide what is already happening (a fault on its way
    up, a close after a lost link): an ``Exception`` inside is logged (one warning line with
    ``what`` failed, the error and ``why`` it is not raised) and swallowed. Ctrl-C and the
    signals (BaseException) still pass. The one way armctl swallows a broad error."""
    try:
        yield
    except Exception as exc:
        log.warning("%s failed (%s: %s); not raised: %s", what, type(exc).__name__, exc, why)

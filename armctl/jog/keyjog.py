"""armctl's jog keys for a program that owns the arm: key names in, limited joint goals out.

:class:`KeyJog` is the jog of ``armctl jog`` without its screen, for a program outside armctl
(the LeRobot keyboard teleoperator is one): the same controller (Cartesian steps and glides
through IK warm-started from the last goal, joint mode, the soft limits, workspace and table,
every refusal the jog's own) and the same fixed-rate loop, driving any
:class:`~armctl.jog.jogged_arm.JoggedArm` the program implements.

    jog = KeyJog(load_config("so101"), my_arm).start()   # my_arm: a JoggedArm
    jog.press("q")                                      # one +X step of the tool
    ...
    jog.stop()

The program keeps three things a screen would own: quitting (``stop()``), help, and torque
(switching it off needs a confirmation the user reads on a screen; a key jog never lets an
arm fall), so those keys mean nothing here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from armctl.errors import ArgumentError
from armctl.jog.controller import JogController
from armctl.jog.keymap import action_for
from armctl.jog.loop import JogLoop
from armctl.jog.params import JogParams

if TYPE_CHECKING:
    from armctl.clock import Clock
    from armctl.config_types import ArmConfig
    from armctl.jog.jogged_arm import JoggedArm

# key actions that belong to the program, not to a jog without a screen (see the module doc)
PROGRAM_KINDS = frozenset({"quit", "help", "torque"})


class KeyJog:
    """The jog of arm config ``config`` driving ``jogged`` (see the module docstring).

    ``clock``: the arm's clock. A stepped one (:class:`armctl.SimClock`, tests) is followed
    and runs no thread: the program calls :meth:`tick` once per control period and advances
    the clock itself. Any other clock is not used: the jog runs its own thread on wall time
    (key timing and the deadman are a person's time). ``gripper``: the opening (0 closed ..
    1 open) the jog starts from, e.g. the gripper's present opening; default fully open.
    The rate is the config's ``safety.control_rate_hz``; the speeds and steps its ``[jog]``.
    """

    def __init__(self, config: ArmConfig, jogged: JoggedArm, *, clock: Clock | None = None,
                 gripper: float | None = None) -> None:
        stepped = clock if clock is not None and clock.stepped else None
        self._stepped = stepped
        self._controller = JogController(config.chain, jogged, JogParams.from_config(config),
                                         clock=stepped)
        if gripper is not None and self._controller.gripper is not None:
            self._controller.gripper = min(max(float(gripper), 0.0), 1.0)
        self._loop = JogLoop(self._controller, clock=stepped)
        self._started = False

    def start(self) -> KeyJog:
        """Start the control loop's thread (none on a stepped clock); returns the jog."""
        if not self._started:
            self._loop.start()
            self._started = True
        return self

    def press(self, key: str) -> bool:
        """One key by its jog name (``"q"``, ``"shift+up"``, ``"space"``: the names of
        :mod:`armctl.jog.keymap`, docs/jog.md's keys); it takes effect at the next control
        cycle. False when the key means nothing to this jog (unbound, or the program's: quit,
        help, torque). Raises what ended the loop's thread, once one did (:attr:`error`)."""
        if self._loop.error is not None:  # the loop's thread died: no key reaches the arm
            raise self._loop.error
        action = action_for(key)
        if action is None or action.kind in PROGRAM_KINDS:
            return False
        self._controller.press(action)
        return True

    def tick(self) -> None:
        """One control cycle now: for a stepped clock, where no thread runs (the program
        calls it once per period, ``1 / safety.control_rate_hz`` s of its clock). Refused on
        wall time, where the jog's own thread ticks (two would race for the arm)."""
        if self._stepped is None:
            raise ArgumentError("KeyJog.tick() is for a stepped clock: on wall time the jog's "
                                "own thread runs the cycles (start() it, then press keys)")
        self._controller.tick()

    @property
    def error(self) -> BaseException | None:
        """What ended the control loop's thread, if something did (then :meth:`press`
        raises it): the program's own exit policy is then due."""
        return self._loop.error

    @property
    def status(self) -> str:
        """The jog's status line, ``"<CODE>: <words>"`` (``"OK: "``, ``"UNREACHABLE: ..."``,
        ``"STOPPED: ..."``), as ``armctl jog`` shows it."""
        return f"{self._controller.status}: {self._controller.status_message}"

    @property
    def steps(self) -> tuple[float, float]:
        """What one tap moves now: (linear m: the tool along X, Y, Z; angular rad: about
        roll, pitch, yaw, and a joint in joint mode). A Shift key takes the config's
        largest step instead."""
        snap = self._controller.snapshot
        return float(snap.linear_step), float(snap.angular_step)

    def stop(self, timeout: float = 2.0) -> None:
        """End the control loop (waits up to ``timeout`` s for the cycle in progress). The
        arm is left as the last goal left it: ending the program's own motion, its exit
        policy, is the program's."""
        self._loop.stop(timeout)

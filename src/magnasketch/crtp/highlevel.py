"""The high-level commander port (8) of the virtual Crazyflie (``crtp_commander_high_level.c``).

Every packet is answered like the firmware does: its first three bytes and the result (0,
``EBUSY`` when the supervisor blocks the command, ``ENOEXEC`` for unknown commands and
definitions out of range, or 1 when the planner refuses a take-off while flying / a landing while
landing: that answer needs the planner's state at arrival, so it is 0 here). Commands (first byte,
then the packed payload cflib sends, group mask second):

===  ==========================  ==========================================================
 0   set group mask ``<BB``      the drone's mask (``hlCommander.groupmask``)
 1/2 take-off / land (legacy)    ``<BBff`` group, height m (absolute), duration s
 3   stop ``<BB``                motors off where the high-level commander has the priority
 4   go_to ``<BBBfffff``         group, relative, x, y, z m, yaw rad, duration s
 5   start trajectory (legacy)   ``<BBBBBf`` group, relative, reversed, id, time scale
 6   define trajectory           ``<BBBBIB`` id, location (1 memory), type (0 Poly4D,
                                 1 compressed), offset, pieces
 7/8 take-off / land             ``<BBff?f`` group, height, yaw, use current yaw, duration
9/10 ... with velocity           ``<BBf?f?f`` group, height, relative, yaw, use current yaw,
                                 velocity m/s (<= 0: ``hlCommander.vtoff`` / ``vland``)
11   spiral ``<BBBBfffff``       group, sideways, clockwise, angle rad, r0, rf, ascent m, s
12   go_to 2 ``<BBBBfffff``      group, relative, linear, x, y, z, yaw, duration
13   start trajectory 2          ``<BBBBBBf`` group, relative position, relative yaw,
                                 reversed, id, time scale
===  ==========================  ==========================================================

A command for other groups (its mask shares no bit with the drone's, and is not 0) is answered 0
and ignored. A packet too short for its command is recorded as ``malformed`` and answered
``ENOEXEC`` (the firmware would read past the packet). Frames: heights and points become board
frame here; uploaded trajectories stay in the positioning frame and are mapped by the planner
with the server's board pose. Every vehicle has ``high_level`` and ``hl_command`` (the
:class:`magnasketch.firmware.interface.Vehicle` contract).
"""

from __future__ import annotations

import errno
import logging
import struct
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from magnasketch.crtp import codec
from magnasketch.firmware.hl_commander import HighLevelCommander
from magnasketch.firmware.supervisor import CAN_FLY

if TYPE_CHECKING:
    from magnasketch.crtp.handlers import CommandHandler

_log = logging.getLogger(__name__)
SET_GROUP_MASK, TAKEOFF, LAND, STOP, GO_TO, START_TRAJECTORY, DEFINE_TRAJECTORY = range(7)
TAKEOFF_2, LAND_2, TAKEOFF_VELOCITY, LAND_VELOCITY, SPIRAL, GO_TO_2, START_TRAJECTORY_2 = range(
    7, 14
)
_FORMATS = {
    SET_GROUP_MASK: "<BB", TAKEOFF: "<BBff", LAND: "<BBff", STOP: "<B",
    GO_TO: "<BBBfffff", START_TRAJECTORY: "<BBBBBf", DEFINE_TRAJECTORY: "<BBBBIB",
    TAKEOFF_2: "<BBff?f", LAND_2: "<BBff?f", TAKEOFF_VELOCITY: "<BBf?f?f",
    LAND_VELOCITY: "<BBf?f?f", SPIRAL: "<BBBBfffff", GO_TO_2: "<BBBBfffff",
    START_TRAJECTORY_2: "<BBBBBBf",
}  # fmt: skip


class HighLevelHandler:
    """Decode high-level commander packets and run them on the vehicle."""

    def __init__(self, commands: CommandHandler) -> None:
        self.commands = commands

    @property
    def hl(self) -> HighLevelCommander:
        """The drone's high-level commander state (memory, definitions, group mask)."""
        return self.commands.srv.vehicle.high_level

    def handle(self, data: bytes) -> None:
        """One packet: run it and answer."""
        try:
            ret = self._command(bytes(data))
        except (struct.error, ValueError, OverflowError) as e:
            self.commands.note("malformed", (codec.PORT_HL, data[0], str(e)))
            ret = errno.ENOEXEC
        reply = bytes(data[:3]).ljust(3, b"\0") + bytes([ret & 0xFF])
        self.commands.srv.send(codec.PORT_HL, 0, reply)

    # ----- helpers -----
    def _gate(self, group: int, blockable: bool = True) -> int | None:
        """The firmware's checks before a command: blocked by the supervisor (EBUSY), then the
        group; None when the command applies."""
        if blockable and not self.commands.srv.vehicle.supervisor_info() & CAN_FLY:
            return errno.EBUSY
        return None if self.hl.in_group(group) else 0

    def _run(self, fn: Callable[[HighLevelCommander, float], object]) -> int:
        """Send a high-level command ``fn(hl, t)``. It runs when it arrives (at once, or in a later
        firmware frame with the simulated radio's latency): a failure there is logged and recorded
        (``error``), never raised into the simulation."""

        def safe(hl: HighLevelCommander, t: float) -> None:
            try:
                with np.errstate(all="ignore"):
                    fn(hl, t)
            except Exception as e:  # noqa: BLE001 - a bad command must not stop the simulation
                _log.warning("high-level command failed on arrival: %r", e)
                self.commands.note("error", (codec.PORT_HL, repr(e)))

        return int(self.commands.srv.vehicle.hl_command(safe))

    # ----- commands -----
    def _command(self, data: bytes) -> int:
        cmd = data[0]
        fmt = _FORMATS.get(cmd)
        if fmt is None:
            self.commands.note("unsupported", (codec.PORT_HL, cmd))
            return errno.ENOEXEC
        if len(data) < struct.calcsize(fmt):
            self.commands.note("malformed", (codec.PORT_HL, cmd, len(data)))
            return errno.ENOEXEC
        v = struct.unpack(fmt, data[: struct.calcsize(fmt)])
        note = self.commands.note
        vehicle = self.commands.srv.vehicle
        if cmd == SET_GROUP_MASK:
            note("hl_group_mask", (v[1],))
            vehicle.set_param("hlCommander.groupmask", v[1])  # the parameter holds the mask
            self.hl.group_mask = v[1]
            return 0
        if cmd == DEFINE_TRAJECTORY:
            _, tid, loc, kind, offset, n = v
            note("hl_define_trajectory", (tid, loc, kind, offset, n))
            return self.hl.define(tid, loc, kind, offset, n)
        if cmd == STOP:
            note("hl_stop", ())
            gate = self._gate(data[1] if len(data) > 1 else 0, blockable=False)
            if gate is not None:
                return gate
            ret = vehicle.hl_stop()
            return 0 if ret == errno.EBUSY else ret  # a blocked commander is stopped already
        if cmd in (TAKEOFF, LAND, TAKEOFF_2, LAND_2, TAKEOFF_VELOCITY, LAND_VELOCITY):
            return self._vertical(cmd, v)
        if cmd in (GO_TO, GO_TO_2):
            return self._go_to(cmd, v)
        if cmd == SPIRAL:
            _, group, side, cw, angle, r0, rf, dz, dur = v
            note("hl_spiral", (angle, r0, rf, dz, dur, bool(side), bool(cw)))
            gate = self._gate(group)
            if gate is not None:
                return gate
            return self._run(lambda hl, t: hl.planner.spiral(angle, r0, rf, dz, dur, t,
                                                             bool(side), bool(cw)))  # fmt: skip
        return self._start(cmd, v)

    def _vertical(self, cmd: int, v: tuple) -> int:
        """Take-off and landing, by duration or with a velocity."""
        vehicle, board = self.commands.srv.vehicle, self.commands.srv.board
        z0 = board.origin_m[2]
        up = cmd in (TAKEOFF, TAKEOFF_2, TAKEOFF_VELOCITY)
        kind = "hl_takeoff" if up else "hl_land"
        if cmd in (TAKEOFF_VELOCITY, LAND_VELOCITY):
            _, group, h, rel, yaw, use_current, vel = v
            self.commands.note(kind, (h, "velocity", vel, bool(rel)))
        else:
            if cmd in (TAKEOFF, LAND):  # removed from cflib; the firmware turns to yaw 0
                _, group, h, dur = v
                yaw, use_current = 0.0, False
            else:
                _, group, h, yaw, use_current, dur = v
            self.commands.note(kind, (h, dur))
        gate = self._gate(group)
        if gate is not None:
            return gate
        yaw_b = None if use_current else board.yaw_to_board(yaw)
        if cmd not in (TAKEOFF_VELOCITY, LAND_VELOCITY):
            fn = vehicle.hl_takeoff if up else vehicle.hl_land
            return fn(h - z0, dur, yaw_rad=yaw_b)
        h_b = h if rel else h - z0

        def with_velocity(hl: HighLevelCommander, t: float) -> None:
            # velocity <= 0: the drone's hlCommander.vtoff / vland (set by its parameters)
            if up:
                hl.takeoff_with_velocity(h_b, bool(rel), yaw_b, vel, t)
            else:
                hl.land_with_velocity(h_b, bool(rel), yaw_b, vel, t)

        return self._run(with_velocity)

    def _go_to(self, cmd: int, v: tuple) -> int:
        """go_to (1 and 2: with the linear flag)."""
        vehicle, board = self.commands.srv.vehicle, self.commands.srv.board
        if cmd == GO_TO:
            _, group, rel, x, y, z, yaw, dur = v
            linear = False
        else:
            _, group, rel, linear, x, y, z, yaw, dur = v
        self.commands.note("hl_go_to", (x, y, z, yaw, dur, bool(rel), *((True,) if linear else ())))
        gate = self._gate(group)
        if gate is not None:
            return gate
        xyz = np.array([x, y, z])
        p = board.vec_to_board(xyz) if rel else board.pos_to_board(xyz)
        yaw_b = yaw if rel else board.yaw_to_board(yaw)  # a relative yaw is a difference
        if not linear:
            return vehicle.hl_go_to(float(p[0]), float(p[1]), float(p[2]), yaw_b, dur,
                                    relative=bool(rel))  # fmt: skip
        goal = np.array(p, float)
        return self._run(lambda hl, t: hl.planner.go_to(goal, yaw_b, dur, t, bool(rel), True))

    def _start(self, cmd: int, v: tuple) -> int:
        """Start a defined trajectory (legacy 5, or 13 with relative yaw)."""
        if cmd == START_TRAJECTORY:
            _, group, rel, rev, tid, scale = v
            rel_yaw = 0
        else:
            _, group, rel, rel_yaw, rev, tid, scale = v
        self.commands.note("hl_start_trajectory", (tid, scale, bool(rel), bool(rel_yaw), bool(rev)))
        gate = self._gate(group)
        if gate is not None:
            return gate
        check = self.hl.check_start(tid, scale, bool(rev))
        if check:
            return check
        board = self.commands.srv.board
        return self._run(
            lambda hl, t: hl.start_trajectory(
                tid,
                t,
                time_scale=scale,
                relative=bool(rel),
                relative_yaw=bool(rel_yaw),
                reversed=bool(rev),
                frame=board,
            )  # fmt: skip
        )

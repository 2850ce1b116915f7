"""Commander and supervisor ports of the virtual Crazyflie: setpoints, notify-stop, high-level
commander, arming and emergency stops.

Formats (from cflib's commander.py / high_level_commander.py / supervisor.py): legacy RPYT
``<fffH`` on port 3; generic commander port 7 channel 0 (stop ``<B``, full state, position
``<Bffff``), channel 1 meta (notify-stop ``<BI``); high-level port 8 (take-off/land v2
``<BBff?f``: group mask, height, yaw, use-current-yaw, duration; go_to ``<BBBfffff`` and v2
``<BBBBfffff``, stop ``<BB``), every packet answered like the firmware does: its first three bytes
and the result (0, ``EBUSY`` when the supervisor refuses, ``ENOEXEC`` for unknown commands);
supervisor port 9: channel 0 queries ``[cmd]`` (0x01-0x0B one bit ``[0x80|cmd, bit]``, 0x0C the
whole ``supervisor.info`` ``[0x8C, uint16]``), channel 1 commands (arm ``[0x01, do_arm]`` ->
``[0x81, success, is_armed]``, crash recovery ``[0x02]`` -> ``[0x82, success, recovered]``,
emergency stop ``[0x03]``, its watchdog ``[0x04]`` -> ``[0x80|cmd]``); the localization port's
legacy emergency stop (6, channel 1, ``[3]`` and watchdog ``[4]``). World-frame values become
board-frame vehicle calls here.
"""

from __future__ import annotations

import errno
import math
import struct
from typing import TYPE_CHECKING

import numpy as np

from magnasketch.crtp import codec
from magnasketch.crtp.record import Received
from magnasketch.firmware.supervisor import IS_ARMED

if TYPE_CHECKING:
    from magnasketch.crtp.server import VirtualCrazyflieServer

HL_SET_GROUP_MASK, HL_TAKEOFF, HL_LAND, HL_STOP, HL_GO_TO = 0, 1, 2, 3, 4
HL_TAKEOFF_2, HL_LAND_2, HL_GO_TO_2 = 7, 8, 12
LOC_EMERGENCY_STOP, LOC_EMERGENCY_STOP_WATCHDOG = 3, 4
SUP_GET_STATE_BITFIELD = 0x0C
SUP_ARM, SUP_RECOVER, SUP_EMERGENCY_STOP, SUP_EMERGENCY_STOP_WATCHDOG = 1, 2, 3, 4


class CommandHandler:
    """Decode commander packets, record them, and drive the vehicle."""

    def __init__(self, srv: VirtualCrazyflieServer) -> None:
        self.srv = srv

    def note(self, kind: str, args: tuple) -> None:
        """Record a command (with whether the drone is airborne right now)."""
        s = self.srv
        s.record.add(Received(s.sim_time(), kind, args, s.airborne()))

    def handle(self, port: int, ch: int, data: bytes) -> None:
        """One packet on a commander-like port."""
        with self.srv._lock:
            if port == 0x3 and ch == 0 and len(data) >= 14:
                self._rpyt(data)
            elif port == 0x7 and ch == 0 and data:
                self._generic(data)
            elif port == 0x7 and ch == 1 and len(data) >= 5 and data[0] == 0:
                (ms,) = struct.unpack("<I", bytes(data[1:5]))
                self.note("notify_stop", (ms,))
                self.srv.vehicle.notify_setpoint_stop(ms)
            elif port == 0x8 and data:
                self._high_level(data)
            elif port == 0x6 and ch == 1 and data[:1] == bytes([LOC_EMERGENCY_STOP]):
                self.emergency_stop()
            elif port == 0x6 and ch == 1 and data[:1] == bytes([LOC_EMERGENCY_STOP_WATCHDOG]):
                self.emergency_stop_watchdog()
            else:
                self.note("unsupported", (port, ch, *data[:4]))

    def _rpyt(self, data: bytes) -> None:
        roll, pitch, yawrate, thrust = struct.unpack("<fffH", bytes(data[:14]))
        if thrust == 0:
            # what cflib's close_link() sends: zero thrust, i.e. motors off
            self.note("rpyt_zero", ())
            self.srv.vehicle.setpoint_stop()
        else:
            self.note("unsupported", ("rpyt", roll, pitch, yawrate, thrust))

    def _generic(self, data: bytes) -> None:
        srv, vehicle, board = self.srv, self.srv.vehicle, self.srv.board
        kind = data[0]
        if kind == codec.TYPE_STOP:
            self.note("stop", ())
            vehicle.setpoint_stop()
        elif kind == codec.TYPE_FULL_STATE and len(data) >= 29:
            if srv.drop > 0 and srv._rng.random() < srv.drop:
                srv.dropped += 1
                return
            pos, vel, acc, q, rates = codec.decode_full_state(data)
            pos_b = board.pos_to_board(pos)
            self.note("full_state", tuple(float(x) for x in pos))
            vel_b, acc_b = board.vec_to_board(np.stack([vel, acc]), at_board=pos_b)
            vehicle.setpoint_full_state(pos_b, vel_b, acc_b, board.quat_to_board(q), rates)
        elif kind == codec.TYPE_POSITION and len(data) >= 17:
            x, y, z, yaw_deg = struct.unpack("<ffff", bytes(data[1:17]))
            pos_b = board.pos_to_board(np.array([x, y, z]))
            self.note("position", (x, y, z, yaw_deg))
            yaw_b = math.degrees(board.yaw_to_board(math.radians(yaw_deg)))
            vehicle.setpoint_position(float(pos_b[0]), float(pos_b[1]), float(pos_b[2]), yaw_b)
        else:
            self.note("unsupported", (0x7, 0, kind))

    def _high_level(self, data: bytes) -> None:
        ret = self._high_level_command(data)
        reply = bytes(data[:3]).ljust(3, b"\0") + bytes([ret & 0xFF])
        self.srv.send(codec.PORT_HL, 0, reply)  # the firmware answers every high-level packet

    def _high_level_command(self, data: bytes) -> int:
        vehicle, board = self.srv.vehicle, self.srv.board
        cmd = data[0]
        z0 = board.origin_m[2]
        if cmd in (HL_TAKEOFF_2, HL_LAND_2) and len(data) >= 15:
            _, _, h, yaw, use_current, dur = struct.unpack("<BBff?f", bytes(data[:15]))
            yaw_b = None if use_current else board.yaw_to_board(yaw)
            return self._takeoff_land(cmd == HL_TAKEOFF_2, h - z0, dur, h, yaw_b)
        if cmd in (HL_TAKEOFF, HL_LAND) and len(data) >= 10:  # removed from the firmware
            _, _, h, dur = struct.unpack("<BBff", bytes(data[:10]))
            return self._takeoff_land(cmd == HL_TAKEOFF, h - z0, dur, h, None)
        if cmd == HL_STOP:
            self.note("hl_stop", ())
            return vehicle.hl_stop()
        if cmd in (HL_GO_TO, HL_GO_TO_2):
            if cmd == HL_GO_TO and len(data) >= 23:
                _, _, rel, x, y, z, yaw, dur = struct.unpack("<BBBfffff", bytes(data[:23]))
            elif cmd == HL_GO_TO_2 and len(data) >= 24:
                _, _, rel, _lin, x, y, z, yaw, dur = struct.unpack("<BBBBfffff", bytes(data[:24]))
            else:
                self.note("unsupported", (0x8, cmd))
                return errno.ENOEXEC
            self.note("hl_go_to", (x, y, z, yaw, dur, bool(rel)))
            if rel:
                p = board.vec_to_board(np.array([x, y, z]))
            else:
                p = board.pos_to_board(np.array([x, y, z]))
            return vehicle.hl_go_to(float(p[0]), float(p[1]), float(p[2]),
                                    board.yaw_to_board(yaw), dur, relative=bool(rel))  # fmt: skip
        if cmd == HL_SET_GROUP_MASK:
            self.note("hl_group_mask", tuple(data[1:2]))
            return 0
        self.note("unsupported", (0x8, cmd))
        return errno.ENOEXEC

    def _takeoff_land(
        self, takeoff: bool, h_board: float, dur: float, h_world: float, yaw_b: float | None
    ) -> int:
        self.note("hl_takeoff" if takeoff else "hl_land", (h_world, dur))
        fn = self.srv.vehicle.hl_takeoff if takeoff else self.srv.vehicle.hl_land
        return fn(h_board, dur, yaw_rad=yaw_b)

    # ----- supervisor -----
    def supervisor(self, ch: int, data: bytes) -> None:
        """One packet on the supervisor port."""
        if not data:
            return
        cmd = data[0]
        with self.srv._lock:
            if ch == 0:
                bits = self.srv.vehicle.supervisor_info()
                if cmd == SUP_GET_STATE_BITFIELD:
                    self._sup_reply(cmd, struct.pack("<H", bits))
                elif 0x01 <= cmd <= 0x0B:
                    self._sup_reply(cmd, bytes([(bits >> (cmd - 1)) & 1]))
            elif ch == 1:
                if cmd == SUP_ARM and len(data) >= 2:
                    self.arm(bool(data[1]))
                elif cmd == SUP_RECOVER:
                    self.recover()
                elif cmd == SUP_EMERGENCY_STOP:
                    self.emergency_stop()
                    self._sup_reply(cmd, b"", ch=1)
                elif cmd == SUP_EMERGENCY_STOP_WATCHDOG:
                    self.emergency_stop_watchdog()
                    self._sup_reply(cmd, b"", ch=1)
                else:
                    self.note("unsupported", (codec.PORT_SUPERVISOR, ch, cmd))

    def _sup_reply(self, cmd: int, body: bytes, ch: int = 0) -> None:
        self.srv.send(codec.PORT_SUPERVISOR, ch, bytes([0x80 | cmd]) + body)

    def arm(self, do_arm: bool) -> None:
        """An arming request (supervisor port, or the platform port of protocol < 12)."""
        vehicle = self.srv.vehicle
        self.note("arm", (do_arm,))
        ok = bool(vehicle.arm(do_arm))
        armed = bool(vehicle.supervisor_info() & IS_ARMED)
        self._sup_reply(SUP_ARM, bytes([ok, armed]), ch=1)

    def recover(self) -> None:
        """A crash-recovery request."""
        ok = bool(self.srv.vehicle.crash_recovery())
        self.note("crash_recovery", (ok,))
        self._sup_reply(SUP_RECOVER, bytes([1, ok]), ch=1)

    def emergency_stop(self) -> None:
        """Emergency stop: motors off, the drone locked."""
        self.note("emergency_stop", ())
        self.srv.vehicle.emergency_stop()

    def emergency_stop_watchdog(self) -> None:
        """Refresh the emergency-stop watchdog."""
        self.srv.vehicle.emergency_stop_watchdog()

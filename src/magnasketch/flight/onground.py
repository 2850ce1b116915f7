"""The flight sequence's steps on the ground: before take-off (parameters, estimator, live checks,
supervisor, arming) and after landing (disarm, parameters restored). A mixin of
:class:`magnasketch.flight.sequence.FlightSequence`, which owns the state it uses."""

from __future__ import annotations

from magnasketch.board import BoardPose
from magnasketch.errors import UserError
from magnasketch.flight.backend import Telemetry
from magnasketch.flight.preflight import (
    IS_FLYING,
    needs_arming,
    ready_to_fly,
    supervisor_problem,
    wait_estimator,
)
from magnasketch.flight.safety import check_start, check_trajectory
from magnasketch.model.attitude import yaw_xyzw

SUPERVISOR_SETTLE_S = 0.5
"""A supervisor state that refuses take-off must last this long before the flight believes it."""


class GroundSteps:
    """Before take-off and after landing."""

    def _prepare(self) -> Telemetry:
        """Parameters, estimator, live checks, supervisor and arming; returns the start sample."""
        backend, flight_cfg, traj = self.backend, self.flight_cfg, self.traj
        self._params.read(backend, self.cfg)
        for w in self._params.warnings:
            self._event(f"warning: {w}")
        self._params_written = True
        self._params.write(backend)
        self.result.params = [f"{n} = {v:g}" for n, v in self._params.writes.items()]
        backend.set_param("commander.enHighLevel", 1)
        tel = wait_estimator(backend, self.cfg, self._tick, lambda: self._abort_reason is None)
        if self._abort_reason is not None:
            return tel
        tel = self._tick()
        self._start = tel.pos.copy()
        self._sp_yaw = yaw_xyzw(tel.quat_xyzw)
        check_start(backend.board.pos_to_world(tel.pos), tel.vbat, self.cfg)
        check_trajectory(traj, self.cfg, backend.board, backend.board.pos_to_world(tel.pos))
        if flight_cfg.upload:  # on the ground: refuse what cannot be uploaded before taking off
            from magnasketch.flight import ppoly

            if not backend.can_upload() or backend.board != BoardPose():
                raise UserError(
                    "uploading a trajectory is simulated only (built-in drone, board frame): "
                    "stream it (the default)"
                )
            self._pieces = ppoly.fit(traj.t, traj.command_pos, flight_cfg.upload_tol_m)
        self._arm()
        return tel

    def _arm(self) -> None:
        """Refuse a drone the supervisor will not fly (re-sampled 0.5 s: it passes through short
        states while it checks itself), arm it where the firmware needs that, and wait until it
        can fly."""
        backend = self.backend
        bits = backend.supervisor_info()
        if bits is None:
            return  # firmware without a supervisor report: the take-off check still applies
        t_end = backend.clock() + SUPERVISOR_SETTLE_S
        while supervisor_problem(bits) and backend.clock() < t_end:
            self._tick()
            bits = backend.supervisor_info() or 0
        why = supervisor_problem(bits)
        if why:
            raise UserError(f"not taking off: {why}")
        if needs_arming(bits):
            backend.arm(True)
            self._armed_here = True
        t_end = backend.clock() + 1.0
        while not ready_to_fly(bits):
            if backend.clock() > t_end:
                raise UserError(
                    f"the drone did not arm (supervisor.info = 0x{bits:04x}): check the battery "
                    "and that it stands level and still"
                )
            self._tick()
            bits = backend.supervisor_info() or 0
        if self._armed_here:
            self._event("armed")

    def _put_back(self) -> None:
        """On the ground with the link up: disarm what was armed (once the supervisor no longer
        counts the drone as flying), restore the parameters. Never raises: the flight's own
        outcome or error is what counts."""
        if self._airborne or not self._link_ok:
            return
        try:
            if self._armed_here and self._on_ground:
                t_end = self.backend.clock() + 3.0
                while (self.backend.supervisor_info() or 0) & IS_FLYING:
                    if self.backend.clock() > t_end:
                        raise UserError("the supervisor still counts it as flying: not disarming")
                    self._tick()
                self.backend.arm(False)
                self._event("disarmed")
        except BaseException as e:  # noqa: BLE001
            self._event(f"not disarmed: {e}")
        try:
            if self._params_written:
                done = self._params.restore(self.backend)
                if done:
                    self._event("restored " + ", ".join(done))
        except BaseException as e:  # noqa: BLE001
            self._event(f"could not restore the parameters: {e}")


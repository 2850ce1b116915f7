"""Stock cflib flies the simulated Crazyflie on attitude and thrust: ``send_setpoint`` (legacy
RPYT, port 3) with the firmware's thrust lock, angle and rate modes (``flightmode.stabModeRoll``)
and ``send_setpoint_manual`` (generic type 11); then a position setpoint and the high-level
commander land it. Real time, kept short; waits are on the simulation's clock."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from magnasketch.config import load_config
from magnasketch.firmware import commander as fc
from magnasketch.firmware import rpyt
from magnasketch.firmware.commander import ABS, OFF, PRIO_CRTP, PRIO_DISABLE, VEL
from magnasketch.sim.vehicle import VirtualCrazyflie


@pytest.fixture(scope="module", autouse=True)
def _drivers() -> None:
    import cflib.crtp

    cflib.crtp.init_drivers()


def _stream(v: VirtualCrazyflie, send: Callable[[], None], seconds: float) -> None:
    """Call ``send`` at 50 Hz for ``seconds`` of simulated time."""
    t_end, wall_end = v.t + seconds, time.monotonic() + 4 * seconds + 5
    while v.t < t_end:
        assert time.monotonic() < wall_end, "the simulation stopped"
        send()
        time.sleep(0.02)


def _roll_deg(v: VirtualCrazyflie) -> float:
    w, x, y, z = v.true_state()[3:7]
    return math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))


def _manual_percent(pwm: float) -> float:
    """cflib's ``send_setpoint_manual`` thrust percentage for a PWM value."""
    return (pwm - 10001) / (60000 - 10001) * 100


def test_rpyt_thrust_lock_angle_and_rate_modes_then_land(serve) -> None:  # noqa: ANN001
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none")
    srv = serve(v)
    z0 = float(v.true_state()[2])
    hover = 42538.0  # this drone's hover PWM (the stylus makes it heavier than a stock one)

    def thrust(vz: float = 0.0) -> int:
        """The pilot's thrust: hover over the tilt, and a z velocity loop (PWM per m/s)."""
        tilt = math.radians(_roll_deg(v))
        return int(hover / max(math.cos(tilt), 0.5) + 10000.0 * (vz - float(v.true_state()[9])))

    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf, cmd = scf.cf, scf.cf.commander
        # thrust before any zero-thrust packet: locked, the motors stay off
        _stream(v, lambda: cmd.send_setpoint(0, 0, 0, 47000), 0.3)
        assert not v.motors().any() and float(v.true_state()[2]) == pytest.approx(z0)
        assert srv.record.kinds()[-1] == "rpyt_zero"
        # a zero packet unlocks it; then the pilot climbs at 0.4 m/s and holds
        cmd.send_setpoint(0, 0, 0, 0)
        _stream(v, lambda: cmd.send_setpoint(0, 0, 0, thrust(0.4)), 0.8)
        _stream(v, lambda: cmd.send_setpoint(0, 0, 0, thrust()), 0.5)
        assert 0.1 < float(v.true_state()[2]) - z0 < 0.6 and abs(v.true_state()[9]) < 0.15
        assert srv.record.kinds()[-1] == "rpyt"
        # angle mode (the default): roll 10 deg is held at 10 deg
        _stream(v, lambda: cmd.send_setpoint(10, 0, 0, thrust()), 0.4)
        assert _roll_deg(v) == pytest.approx(10.0, abs=2.0)
        _stream(v, lambda: cmd.send_setpoint(0, 0, 0, thrust()), 0.3)
        assert abs(_roll_deg(v)) < 2.0
        # rate mode: 20 deg/s of roll rate, then 0 deg/s holds the angle reached
        cf.param.set_value("flightmode.stabModeRoll", 0)
        assert srv.wait_for(lambda: v.get_param("flightmode.stabModeRoll") == 0, 2.0)
        _stream(v, lambda: cmd.send_setpoint(20, 0, 0, thrust()), 0.4)
        assert math.degrees(v.true_state()[10]) == pytest.approx(20.0, abs=5.0)
        rolled = _roll_deg(v)
        assert 4.0 < rolled < 12.0
        _stream(v, lambda: cmd.send_setpoint(0, 0, 0, thrust()), 0.3)
        assert _roll_deg(v) == pytest.approx(rolled, abs=3.0)  # no return to level
        cf.param.set_value("flightmode.stabModeRoll", 1)
        assert srv.wait_for(lambda: v.get_param("flightmode.stabModeRoll") == 1, 2.0)
        # manual setpoint (no thrust lock): level again
        _stream(v, lambda: cmd.send_setpoint_manual(0, 0, 0, _manual_percent(thrust()), False),
                0.4)  # fmt: skip
        assert abs(_roll_deg(v)) < 2.0 and srv.record.kinds()[-1] == "manual"
        # hand over to position setpoints, then the high-level commander lands it
        x, y = (float(c) for c in v.true_state()[0:2])
        _stream(v, lambda: cmd.send_position_setpoint(x, y, 0.3, 0), 2.5)
        assert np.linalg.norm(v.true_state()[0:3] - [x, y, 0.3]) < 0.05
        cmd.send_notify_setpoint_stop()
        cf.high_level_commander.land(0.0, 2.5)
        assert srv.wait_for(lambda: v.true_state()[2] < v.stand_z(x, y) + 0.003, 6.0)
    assert v.status == "ok" and not v.crashed


def test_rpyt_decoder_follows_the_flight_modes() -> None:
    params = {"flightmode.althold": 0, "flightmode.poshold": 0, "flightmode.posSet": 0,
              "flightmode.yawMode": 2, "flightmode.stabModeRoll": 1,
              "flightmode.stabModePitch": 1, "flightmode.stabModeYaw": 0}  # fmt: skip
    dec = rpyt.RpytDecoder()
    sp = dec.decode((5.0, -3.0, 30.0, 40000), params.__getitem__, PRIO_DISABLE)
    assert sp is not None and sp.thrust == 0  # locked at boot
    dec.decode((0.0, 0.0, 0.0, 0), params.__getitem__, PRIO_CRTP)
    sp = dec.decode((5.0, -3.0, 30.0, 65000), params.__getitem__, PRIO_CRTP)
    assert sp is not None and sp.thrust == rpyt.MAX_THRUST and sp.attitude_deg == (5.0, -3.0)
    assert sp.modes == (OFF, OFF, OFF, ABS, ABS, VEL, OFF)
    assert sp.rates[2] == pytest.approx(math.radians(-30.0))  # the legacy yaw rate is inverted
    assert dec.decode((0.0, 0.0, 0.0, 900), params.__getitem__, PRIO_CRTP).thrust == 0  # < MIN
    # a boot (priority disabled) locks it again
    assert dec.decode((0.0, 0.0, 0.0, 40000), params.__getitem__, PRIO_DISABLE).thrust == 0
    dec.decode((0.0, 0.0, 0.0, 0), params.__getitem__, PRIO_CRTP)
    # plus-mode turns roll/pitch by 45 deg; alt-hold makes the thrust a z velocity
    sp = dec.decode((10.0, 0.0, 0.0, 49150), {**params, "flightmode.yawMode": 1,
                                              "flightmode.althold": 1}.__getitem__, PRIO_CRTP)  # fmt: skip
    assert sp.attitude_deg == pytest.approx((10 / math.sqrt(2), 10 / math.sqrt(2)))
    assert sp.modes[2] == VEL and sp.vel[2] == pytest.approx(0.5, abs=1e-3) and sp.thrust == 0
    # pos-hold: x/y velocity from pitch / roll; pos-set: an absolute position and yaw
    sp = dec.decode((3.0, 6.0, 0.0, 30000), {**params, "flightmode.poshold": 1}.__getitem__, 2)
    assert sp.modes[:2] == (VEL, VEL) and tuple(sp.vel[:2]) == pytest.approx((0.2, 0.1))
    sp = dec.decode((0.5, -1.0, 90.0, 1200), {**params, "flightmode.posSet": 1}.__getitem__, 2)
    assert sp.modes[:3] == (ABS, ABS, ABS) and sp.modes[5] == ABS
    assert tuple(sp.pos) == pytest.approx((1.0, 0.5, 1.2)) and sp.yaw == pytest.approx(math.pi / 2)
    # pitch in rate mode, yaw in angle mode: the pitch rate and an absolute yaw (not inverted)
    sp = dec.decode((0.0, 8.0, 45.0, 30000), {**params, "flightmode.stabModePitch": 0,
                                              "flightmode.stabModeYaw": 1}.__getitem__, 2)  # fmt: skip
    assert sp.modes[3:6] == (ABS, VEL, ABS) and sp.attitude_deg == (0.0, 0.0)
    assert sp.rates[1] == pytest.approx(math.radians(8.0)) and sp.yaw == pytest.approx(math.pi / 4)
    # carefree: the firmware asserts
    assert dec.decode((0.0, 0.0, 0.0, 0), {**params, "flightmode.yawMode": 0}.__getitem__, 2) is None


def test_manual_and_cppm_decoders() -> None:
    import struct

    sp = rpyt.manual(struct.pack(rpyt.MANUAL_FMT, 4.0, 2.0, 10.0, 30000, 1))
    assert sp.modes[3:5] == (VEL, VEL) and sp.rates[0] == pytest.approx(math.radians(4.0))
    assert sp.rates[2] == pytest.approx(math.radians(10.0)) and sp.thrust == 30000
    body = struct.pack("<B4H", 0, 2000, 1500, 1000, 1500)  # roll full right stick, no aux
    assert rpyt.cppm_size(body) == 9
    sp = rpyt.cppm(body)
    assert sp.attitude_deg == pytest.approx((-50.0, 0.0)) and sp.modes[3] == ABS
    assert sp.rates[2] == pytest.approx(math.radians(400.0)) and sp.thrust == pytest.approx(32767.5)
    body = struct.pack("<B5H", 1, 1500, 1750, 1500, 1000, 1000)  # aux 0 low: rate mode
    sp = rpyt.cppm(body)
    assert sp.modes[3] == VEL and sp.rates[1] == pytest.approx(math.radians(-360.0))
    assert sp.thrust == 0


def test_cppm_and_manual_packets_reach_the_drone_and_bad_sizes_are_refused(serve) -> None:  # noqa: ANN001
    import struct

    from cflib.crtp.crtpstack import CRTPPacket
    from standin import KinematicStandIn

    srv = serve(KinematicStandIn(load_config(), noise="none"))
    got: list[fc.Setpoint] = []
    srv.vehicle.setpoint = got.append  # what the handler decodes, in the board frame

    def send(cf: Crazyflie, data: bytes) -> None:
        pk = CRTPPacket()
        pk.set_header(0x7, 0)
        pk.data = data
        cf.send_packet(pk)

    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf = scf.cf
        send(cf, struct.pack("<BB5H", 3, 1, 1500, 1500, 1500, 1500, 1000))  # aux 0 low: rates
        send(cf, struct.pack("<BB4H", 3, 1, 1500, 1500, 1500, 1500))  # an aux channel missing
        send(cf, struct.pack("<B", 11) + struct.pack(rpyt.MANUAL_FMT, 1.0, 2.0, 3.0, 20000, 0))
        send(cf, struct.pack("<B", 11) + bytes(5))  # too short
        assert srv.wait_for(lambda: len(srv.record.kinds()) >= 4, 3.0)
    assert srv.record.kinds()[:4] == ["cppm", "malformed", "manual", "malformed"]
    assert [sp.kind for sp in got] == [fc.CPPM, fc.MANUAL, fc.RPYT]  # and close_link's zero
    assert got[0].modes[3] == VEL and got[0].thrust == pytest.approx(32767.5)
    assert got[1].attitude_deg == (1.0, 2.0) and got[1].thrust == 20000

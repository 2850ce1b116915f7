"""Flying a drawing in parts: one flight per battery, a question between them, a swap, a stop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import figure8, phases, with_pos

from magnasketch.board import BoardPose
from magnasketch.config import override
from magnasketch.errors import UserError
from magnasketch.flight.parts import PartFlight, fly_parts, join_logs, parking_config
from magnasketch.flight.run import make_backend
from magnasketch.flightlog import MODES, read_flight_log

PARK = (0.0, -0.25)


def two_parts(tmp: Path) -> list[PartFlight]:
    """The two halves of a short figure-8, board frame."""
    t = figure8(2.0, a_m=0.05)
    half = len(t) // 2
    a = with_pos(t, t.pos)
    parts = []
    for k, sl in enumerate((slice(0, half + 1), slice(half, len(t))), 1):
        sub = type(a)(t=a.t[sl] - a.t[sl][0], x=a.x[sl], acc=a.acc[sl], u=a.u[sl])
        parts.append(PartFlight(k, tmp / f"part_{k}", sub, [sub.pos[:, :2].copy()], 10.0))
    return parts


def config(sag: float = 0.004):  # noqa: ANN201
    from helpers import fast_config

    # moves slow enough to stop where they aim (fast_config's overshoot by centimetres)
    return override(fast_config(goto_speed_mps=0.2, settle_s=0.3), {"sim": {"battery_sag_Vps": sag}})


def fly(tmp: Path, cfg, ask):  # noqa: ANN001, ANN201
    parts = two_parts(tmp)
    backend = make_backend("sim://", cfg, BoardPose(), seed=0, start_xy=PARK)
    said: list[str] = []
    return parts, fly_parts(parts, backend, cfg, ask=ask, say=said.append), said


def test_both_parts_fly_with_a_fresh_battery_and_land_at_the_parking_spot(tmp_path: Path) -> None:
    asked: list[str] = []
    parts, results, said = fly(tmp_path, config(), lambda q: asked.append(q) or True)
    assert [r.status for r in results] == ["landed", "landed"]
    assert len(asked) == 1 and "charged battery" in asked[0] and "part 2" in asked[0]
    assert any("battery swapped" in s for s in said)
    logs = [read_flight_log(p.folder / "log.csv") for p in parts]
    for log in logs:
        assert phases(log)[:2] == ["idle", "takeoff"] and phases(log)[-1] == "landed"
        for row in (0, -1):  # took off from and landed at the parking spot, off the board
            np.testing.assert_allclose(log.cols("true_x", "true_y")[row], PARK, atol=0.02)
        ink = log.col("ink") > 0.5
        assert not np.any(ink & (log.col("mode") != MODES.index("draw")) & (log.col("tip_y") < -0.16))
    v1, v2 = logs[0].col("vbat"), logs[1].col("vbat")
    assert v2[0] > np.nanmin(v1) + 0.02  # the second part started on a full battery
    # the second part started drawing where the first stopped
    end1 = logs[0].cols("ref_x", "ref_y")[logs[0].col("mode") == MODES.index("draw")][-1]
    start2 = logs[1].cols("ref_x", "ref_y")[logs[1].col("mode") == MODES.index("draw")][0]
    if np.all(np.isfinite(end1)) and np.all(np.isfinite(start2)):
        np.testing.assert_allclose(end1, start2, atol=1e-9)
    np.testing.assert_allclose(parts[0].setpoints.pos[-1], parts[1].setpoints.pos[0])
    out = tmp_path / "log.csv"
    join_logs([p.folder for p in parts], out)
    joined = read_flight_log(out)
    assert len(joined.data) == sum(len(x.data) for x in logs)
    assert np.all(np.diff(joined.col("t")) > 0)


def test_declining_the_battery_question_stops_on_the_ground(tmp_path: Path) -> None:
    parts, results, said = fly(tmp_path, config(), lambda q: False)
    assert [r.status for r in results] == ["landed"]
    assert not (parts[1].folder / "log.csv").exists()
    assert any("--from-part 2" in s for s in said)


def test_low_battery_in_a_part_lands_and_flies_no_more(tmp_path: Path) -> None:
    asked: list[str] = []
    parts, results, said = fly(tmp_path, config(sag=0.15), lambda q: asked.append(q) or True)
    assert len(results) == 1 and results[0].status == "aborted"
    assert "battery low" in results[0].reason and results[0].took_off
    assert not asked and not (parts[1].folder / "log.csv").exists()
    log = read_flight_log(parts[0].folder / "log.csv")
    assert phases(log)[-1] == "landed"


def test_a_parking_spot_on_the_board_is_refused() -> None:
    cfg = override(config(), {"battery": {"parking_xy_m": (0.05, 0.0)}})
    with pytest.raises(UserError, match="off the board"):
        parking_config(cfg)
    fc = parking_config(config()).flight
    assert not fc.land_at_takeoff and tuple(fc.landing_xy_m) == PARK


def test_a_drone_put_back_elsewhere_after_the_swap_is_refused(tmp_path: Path) -> None:
    class Moved:  # the user puts the drone back 10 cm away
        def __init__(self, backend) -> None:  # noqa: ANN001
            self.b = backend

        def __getattr__(self, name: str):  # noqa: ANN204
            return getattr(self.b, name)

        def swap_battery(self) -> None:
            v = self.b.vehicle
            v.swap_battery()
            v.x[0] += 0.1
            v.reboot()  # stands there, estimate restarted

    cfg = config()
    parts = two_parts(tmp_path)
    backend = Moved(make_backend("sim://", cfg, BoardPose(), seed=0, start_xy=PARK))
    with pytest.raises(UserError, match="from where it landed"):
        fly_parts(parts, backend, cfg, ask=lambda q: True, say=lambda s: None)
    assert not (parts[1].folder / "log.csv").exists()

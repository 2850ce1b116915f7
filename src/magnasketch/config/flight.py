"""Real-flight settings (owned by the flight stage).

Positions given here are in the positioning system's frame (Lighthouse / motion capture) unless the
doc says "board frame". The board pose (``board_origin_m``, ``board_yaw_rad``) maps one to the other;
it is applied in one place, :mod:`magnasketch.board`.
"""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld

MAP_TERMS = (6, 10)
"""Coefficients per axis of the board correction map: 6 = quadratic (1, x, y, x^2, xy, y^2),
10 = cubic (then x^3, x^2 y, x y^2, y^3); board xy in m."""


@dataclass(frozen=True)
class FlightConfig:
    """Flight sequence, board placement in the positioning frame, and safety limits."""

    takeoff_height_m: float = fld(0.25, "m", "take-off height above the start (streamed)")
    takeoff_speed_mps: float = fld(0.5, "m/s", "take-off speed (streamed)")
    board_origin_m: tuple[float, float, float] = fld(
        (0.0, 0.0, 0.0), "m", "board centre in the positioning frame (z = drawing surface)"
    )
    board_yaw_rad: float = fld(0.0, "rad", "board x axis yaw in the positioning frame")
    board_grid: int = fld(
        5,
        "",
        "points per side that calibrate-board measures: 2 = the four corners (pose only), "
        "3 = a 3 x 3 grid that also maps the positioning error over the board (quadratic), "
        "4+ = a cubic map (Lighthouse's error has mm-scale structure over 0.1-0.3 m); 5 x 5 "
        "averages out more of the placement error than 4 x 4 (docs/board-calibration.md)",
    )
    board_map_x_m: tuple[float, ...] = fld(
        (0.0,) * 6,
        "m",
        "correction map (calibrate-board): x offset where the positioning system reads a board "
        "point, coefficients of 1, x, y, x^2, xy, y^2 [, x^3, x^2 y, x y^2, y^3] (board xy in m); "
        "zeros = none",
    )
    board_map_y_m: tuple[float, ...] = fld((0.0,) * 6, "m", "correction map: y offset (as x)")
    board_map_z_m: tuple[float, ...] = fld((0.0,) * 6, "m", "correction map: z offset (as x)")
    board_map_extent_m: tuple[float, float] = fld(
        (0.0, 0.0), "m", "half width and height of the mapped area; the map is constant beyond it"
    )
    board_map_error_sd_m: float = fld(
        0.0025,
        "m",
        "calibrate-board: the positioning error's size the correction map expects (SD); it holds "
        "the map's curved terms to what such an error makes, so the map does not fit the "
        "placement error (0 = plain least squares; docs/board-calibration.md)",
    )
    board_map_wavelength_m: float = fld(
        1.0, "m", "calibrate-board: the spatial scale of that positioning error"
    )
    board_placement_sd_m: float = fld(
        0.001,
        "m",
        "calibrate-board: how far from each mark you hold the stylus tip (SD per axis); the map "
        "trusts each point this much",
    )
    volume_min_m: tuple[float, float, float] = fld((-1.0, -1.0, -0.05), "m", "flight volume min")
    volume_max_m: tuple[float, float, float] = fld((1.0, 1.0, 1.0), "m", "flight volume max")
    max_speed_mps: float = fld(1.0, "m/s", "refuse trajectories faster than this")
    thrust_base_pwm: float = fld(
        0.0,
        "PWM",
        "set the PID's hover feed-forward posCtlPid.thrustBase before flying (0 = leave the "
        "firmware's 36000, tuned for a bare Crazyflie; a stylus makes the drone heavier)",
    )
    setpoints: str = fld(
        "compensated",
        "",
        "'compensated': position setpoints learned in the simulator so the onboard controller "
        "follows the trajectory; 'trajectory': send the trajectory as it is (the paper)",
    )
    compensation_iterations: int = fld(6, "", "simulated flights used to learn the setpoints")
    learn_tip: bool = fld(
        True,
        "",
        "learn the setpoints on where the simulated stylus tip draws (else on the drone's body "
        "following the optimised trajectory)",
    )
    max_command_offset_m: float = fld(
        0.15, "m", "refuse compensated setpoints further than this from the trajectory"
    )
    max_tilt_deg: float = fld(20.0, "deg", "refuse trajectories tilting more than this")
    min_battery_V: float = fld(3.4, "V", "refuse to fly / land below this battery voltage")
    link_timeout_s: float = fld(1.0, "s", "no telemetry for this long counts as a lost link")
    controller: str = fld(
        "mellinger",
        "",
        "onboard controller for the flight: 'mellinger' (uses the setpoint's velocity and "
        "acceleration; the more accurate in benchmarks/accuracy.py) or 'pid' (the firmware default)",
    )
    send_rates: bool = fld(
        False,
        "",
        "send the trajectory's body rates in full-state setpoints (Mellinger feeds them forward; "
        "off by default: zero rates drew closer in the simulator)",
    )
    upload: bool = fld(
        False,
        "",
        "simulator only: upload the drawing as piecewise polynomials (31 pieces at most) and run it "
        "on the high-level commander instead of streaming it ([flight] upload = true in a --config file)",
    )
    upload_tol_m: float = fld(
        1e-4, "m", "largest deviation of the uploaded polynomials from the setpoints"
    )
    goto_speed_mps: float = fld(0.2, "m/s", "speed of the streamed moves between points")
    approach_height_m: float = fld(0.05, "m", "hover this high above the first point first")
    descend_speed_mps: float = fld(0.05, "m/s", "speed of the descent to the first point")
    hold_s: float = fld(1.0, "s", "stream the first point this long before drawing")
    lift_height_m: float = fld(0.05, "m", "lift this far up after the last point (or on abort)")
    lift_speed_mps: float = fld(0.1, "m/s", "speed of the streamed lift off the board")
    lift_timeout_s: float = fld(3.0, "s", "keep pulling up this long at most until off the board")
    land_speed_mps: float = fld(0.2, "m/s", "high-level landing speed")
    settle_s: float = fld(0.3, "s", "hold this long after each move")
    land_at_takeoff: bool = fld(True, "", "land where the drone took off (else at landing_xy_m)")
    landing_xy_m: tuple[float, float] = fld((0.0, 0.0), "m", "landing point, board frame")
    estimator_var_max_m2: float = fld(
        1e-3,
        "m^2",
        "Kalman position variance (kalman.varX/Y/Z) below which the estimate is usable, before "
        "take-off and in flight",
    )
    estimator_settle_s: float = fld(
        1.0, "s", "the position fix must be good and steady this long before take-off"
    )
    positioning_timeout_s: float = fld(
        0.3, "s", "in flight, land when no base station has been in view this long"
    )
    mellinger_mass_kg: float = fld(
        0.0,
        "kg",
        "ctrlMel.mass written before a Mellinger flight (0 = the model's total mass, airframe + "
        "stylus; the firmware's default is a bare Crazyflie's)",
    )
    mellinger_mass_thrust: float = fld(
        0.0,
        "PWM/N",
        "ctrlMel.massThrust (newtons to PWM) written before a Mellinger flight and restored after "
        "it (0 = leave the drone's); identify sets it from the thrust it measured",
    )
    mellinger_xy_gains: tuple[float, ...] = fld(
        (),
        "N/m, N s/m, N/(m s), m s",
        "ctrlMel.kp_xy, kd_xy, ki_xy, i_range_xy to write before a Mellinger flight and restore "
        "after it (empty = leave the drone's; stiffer ones for a drone pushed around by a slow "
        "lateral disturbance: docs/disturbance.md)",
    )
    mellinger_z_gains: tuple[float, ...] = fld(
        (),
        "N/m, N s/m, N/(m s), m s",
        "ctrlMel.kp_z, kd_z, ki_z, i_range_z to write before a Mellinger flight and restore after "
        "it (empty = leave the drone's); identify sets a softer kp_z for a drone whose estimate "
        "and motors lag so much that the stock one makes the stylus bounce",
    )
    mellinger_att_gains: tuple[float, ...] = fld(
        (),
        "PWM/rad, PWM s/rad",
        "ctrlMel.kR_xy, kw_xy to write before a Mellinger flight and restore after it (empty = "
        "leave the drone's; stiffer position gains need a faster roll/pitch loop)",
    )
    estimator_timeout_s: float = fld(10.0, "s", "give up waiting for the estimator after this")
    connect_timeout_s: float = fld(15.0, "s", "give up connecting after this")
    volume_margin_m: float = fld(0.05, "m", "in flight, abort when the estimate leaves the volume")
    battery_sustain_s: float = fld(0.5, "s", "battery must stay low this long to trigger landing")
    landed_height_m: float = fld(0.03, "m", "landed when this close above the take-off height")
    min_dt_s: float = fld(0.005, "s", "refuse trajectories sampled faster than this")
    max_dt_s: float = fld(0.05, "s", "refuse trajectories sampled slower than this")
    realtime_priority: int = fld(
        0, "", "SCHED_FIFO priority (1-99) for the link's threads, 0 = normal (needs root)"
    )
    max_late_s: float = fld(0.05, "s", "skip setpoints that are this late rather than burst them")

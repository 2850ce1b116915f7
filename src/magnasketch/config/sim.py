"""Simulator settings (owned by the simulator stage).

Firmware gains and limits default to the stock Crazyflie 2.x values (``platform_defaults_cf2.h``,
``position_controller_pid.c``, ``controller_mellinger.c``); the motor curve defaults to a published
Crazyflie 2.0 system identification (per-motor thrust as a quadratic in the PWM ratio).
"""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld
from magnasketch.errors import UserError


@dataclass(frozen=True)
class SimConfig:
    """Virtual Crazyflie: physics, firmware, sensors, radio, board/ink, crash rules."""

    physics_hz: float = fld(1000.0, "Hz", "rigid-body integration rate (the firmware's main loop)")
    noise: str = fld("lighthouse", "", "position estimate noise: 'lighthouse' or 'none'")
    seed: int = fld(0, "", "random seed")
    ink_width_m: float = fld(0.001, "m", "width of the line the stylus leaves")
    ink_resolution_m: float = fld(0.0005, "m", "board image pixel size (<= 0.5 mm)")
    ink_gap_m: float = fld(1e-4, "m", "the tip inks where its gap to the board is below this")

    # --- firmware PID (stock CF2 defaults) ---
    pid_pos_xy: tuple[float, float] = fld((2.0, 0.0), "1/s, 1/s^2", "position x/y PID (kp, ki)")
    pid_pos_z: tuple[float, float] = fld((2.0, 0.5), "1/s, 1/s^2", "position z PID (kp, ki)")
    pid_vel_xy: tuple[float, float] = fld(
        (25.0, 1.0), "deg/(m/s), deg/m", "velocity x/y PID (kp, ki), output a tilt angle"
    )
    pid_vel_z: tuple[float, float] = fld(
        (25.0, 15.0), "1000 PWM/(m/s)", "velocity z PID (kp, ki), output scaled by 1000 PWM"
    )
    pid_att_rp: tuple[float, float, float] = fld(
        (6.0, 3.0, 20.0), "1/s, 1/s^2, deg s", "attitude roll/pitch PID (kp, ki, i-limit)"
    )
    pid_att_yaw: tuple[float, float, float, float] = fld(
        (6.0, 1.0, 0.35, 360.0), "1/s, 1/s^2, 1, deg s", "attitude yaw PID (kp, ki, kd, i-limit)"
    )
    pid_rate_rp: tuple[float, float, float, float] = fld(
        (250.0, 500.0, 2.5, 33.3), "PWM/(deg/s) ...", "rate roll/pitch PID (kp, ki, kd, i-limit)"
    )
    pid_rate_yaw: tuple[float, float, float] = fld(
        (120.0, 16.7, 166.7), "PWM/(deg/s) ...", "rate yaw PID (kp, ki, i-limit)"
    )
    pid_integration_limit: float = fld(5000.0, "", "default PID integral limit (position loops)")
    pid_filter_cutoff_hz: float = fld(20.0, "Hz", "low-pass on the position/velocity PID D terms")
    pid_reset_on_mode_change: bool = fld(
        True,
        "",
        "reset the PID controller when the setpoint mode changes (firmware 2026.08, PR #1645); "
        "firmware up to 2025.12 (the paper flew 2024) resets it only while the thrust is 0",
    )
    thrust_base_pwm: float = fld(
        36000.0,
        "PWM",
        "the drone's stored posCtlPid.thrustBase, the PID's hover feed-forward (of 65535)",
    )
    thrust_min_pwm: float = fld(20000.0, "PWM", "PID minimum thrust while flying")
    rp_limit_deg: float = fld(20.0, "deg", "PID roll/pitch limit")
    vel_max_mps: float = fld(1.0, "m/s", "PID position loop velocity limit (x 1.1 overhead)")

    # --- firmware Mellinger (stock defaults) ---
    mel_pos_xy: tuple[float, float, float, float] = fld(
        (0.4, 0.2, 0.05, 2.0), "N/m, N s/m, N/(m s), m s", "xy (kp, kd, ki, i-range)"
    )
    mel_pos_z: tuple[float, float, float, float] = fld(
        (1.25, 0.4, 0.05, 0.4), "N/m, N s/m, N/(m s), m s", "z (kp, kd, ki, i-range)"
    )
    mel_att_xy: tuple[float, float, float, float, float] = fld(
        (70000.0, 20000.0, 0.0, 1.0, 200.0), "PWM", "roll/pitch (kR, kw, ki_m, i-range, kd_omega)"
    )
    mel_att_z: tuple[float, float, float, float] = fld(
        (60000.0, 12000.0, 500.0, 1500.0), "PWM", "yaw (kR, kw, ki_m, i-range)"
    )
    mel_mass_kg: float = fld(
        0.029,
        "kg",
        "the drone's ctrlMel.mass before a flight writes it (firmware default CF_MASS, a bare "
        "Crazyflie 2.x; 0 = the model's total mass)",
    )
    mel_mass_thrust: float = fld(
        132000.0,
        "PWM/N",
        "Mellinger thrust scale, newtons to PWM (0 = match the motor curve at hover)",
    )

    # --- motors, battery ---
    motor_model: str = fld("quadratic", "", "PWM to thrust: 'quadratic' (CF2.0 sys-id) or 'linear'")
    motor_thrust_poly_N: tuple[float, float, float] = fld(
        (0.09149, 0.06767, 0.000548),
        "N",
        "per-motor thrust a r^2 + b r + c at PWM ratio r (battery-compensated), quadratic model",
    )
    motor_tau_s: float = fld(0.015, "s", "first-order motor/propeller response time (0 = none)")
    battery_full_V: float = fld(4.15, "V", "battery voltage at rest, full")
    battery_sag_Vps: float = fld(
        0.00175,
        "V/s",
        "discharge while the motors run: 0.00175 reaches flight.min_battery_V after 5.0 min of "
        "hover, a 250 mAh Crazyflie 2.1 with the stylus (magnasketch.planning.battery)",
    )
    battery_load_V: float = fld(0.35, "V", "voltage drop at full throttle on all motors")

    # --- state estimate (Lighthouse + Kalman) ---
    lighthouse_jitter_m: float = fld(
        0.001,
        "m",
        "position noise SD per axis in flight (sources: docs/positioning.md)",
    )
    lighthouse_jitter_tau_s: float = fld(
        0.045,
        "s",
        "correlation time of that noise, 0 = white (the Kalman filter smooths it)",
    )
    lighthouse_jitter_axes: tuple[float, float, float] = fld(
        (1.0, 1.0, 1.0),
        "1",
        "per-axis scale of that noise, board x, y, z (the base stations' geometry makes some "
        "axes noisier)",
    )
    lighthouse_field_m: float = fld(
        0.005,
        "m",
        "position-dependent error of the positioning system, SD",
    )
    lighthouse_field_axes: tuple[float, float, float] = fld(
        (0.85, 0.9, 1.3),
        "1",
        "per-axis scale of that error, x, y, z",
    )
    lighthouse_field_scale_m: float = fld(
        1.0,
        "m",
        "wavelength of that error field",
    )
    board_calibration: str = fld(
        "grid",
        "",
        "how the board was measured with the same positioning system: 'grid' (calibrate-board on "
        "flight.board_grid points per side: the pose and error map such a calibration fits), "
        "'origin' (one point: the board origin's position, no yaw or map; how the paper set its "
        "offsets) or 'none' (the nominal pose); only what it cannot see remains",
    )
    calibration_placement_m: float = fld(
        0.001,
        "m",
        "calibrate-board: how far from each board mark the person holds the stylus tip, SD per "
        "axis (source: docs/board-calibration.md)",
    )
    board_recheck: bool = fld(
        False,
        "",
        "the person re-checks the board right before the flight (calibrate-board --recheck: one "
        "marked point, held calibration_placement_m off it, averaged 1 s): the pose then follows "
        "the positioning's shift since the calibration",
    )
    lighthouse_bias_m: float = fld(
        0.00025,
        "m",
        "slow drift of the estimate over time, SD per axis",
    )
    lighthouse_bias_tau_s: float = fld(30.0, "s", "correlation time of the drift")
    lighthouse_flight_offset_m: tuple[float, float, float] = fld(
        (0.0024, 0.0017, 0.0005),
        "m",
        "how far the positioning has moved between calibrating the board and this flight, SD per "
        "axis (x, y, z), drawn once per flight (source: docs/positioning.md)",
    )
    velocity_noise_mps: float = fld(0.003, "m/s", "white velocity-estimate noise SD per axis")
    gyro_noise_radps: float = fld(0.002, "rad/s", "white gyro noise SD per axis")
    attitude_error_deg: float = fld(
        0.0,
        "deg",
        "roll/pitch estimate error SD per axis (the attitude the controllers see minus the true "
        "one; first-order Gauss-Markov): the drone holds a true tilt off by this, a slow lateral "
        "force the position loop rejects only partly; 0 = the estimate is the true attitude "
        "(the paper's flights: 0.5, docs/calibration.md)",
    )
    attitude_error_tau_s: float = fld(1.5, "s", "correlation time of that error")
    estimate_delay_s: float = fld(0.0, "s", "age of the position estimate the controller uses")
    lighthouse_visible: bool = fld(
        True,
        "",
        "base stations in view of the deck (false: no positioning; the Kalman filter dead-reckons "
        "on the IMU from where a reset put it, and its position variances stay high)",
    )
    lighthouse_lost_after_s: float = fld(
        0.0, "s", "the base stations drop out this long after the start (simulated time), 0 = never"
    )

    # --- supervisor ---
    motors_require_arming: bool = fld(
        False,
        "",
        "firmware built with CONFIG_MOTORS_REQUIRE_ARMING (Crazyflie 2.1 Brushless, Bolt): "
        "setpoints are zeroed and high-level commands refused until the drone is armed",
    )

    # --- radio (setpoint transport) ---
    radio_latency_s: float = fld(0.0, "s", "setpoint latency PC -> drone")
    radio_jitter_s: float = fld(0.0, "s", "uniform extra latency 0..this")
    radio_loss: float = fld(0.0, "1", "fraction of streamed setpoints lost")
    radio_downlink_pps: float = fld(
        500.0,
        "1/s",
        "sim-server: downlink packets per second the radio link carries (0 = no limit)",
    )
    radio_tx_queue: int = fld(
        200, "", "sim-server: the firmware's CRTP transmit queue; log packets beyond it are dropped"
    )
    radio_uplink_pps: float = fld(
        500.0,
        "1/s",
        "sim-server: uplink packets per second the radio link carries, one per radio transaction "
        "like the downlink (0 = no limit; docs/simulator.md, 'The radio link')",
    )
    radio_limit_handshake: bool = fld(
        False,
        "",
        "sim-server: the connect handshake (TOC and parameter downloads) goes through the radio's "
        "packet budget too, as on a real link (a cache-less connect then takes ~2 s); false: it "
        "is answered at once, to keep tests fast",
    )

    # --- ground, room, crash ---
    room_min_m: tuple[float, float, float] = fld(
        (-2.5, -2.5, -0.1), "m", "the room the virtual drone flies in (board frame): walls, floor"
    )
    room_max_m: tuple[float, float, float] = fld(
        (2.5, 2.5, 2.5), "m", "the room's other walls and its ceiling; hitting them is a crash"
    )
    floor_z_m: float = fld(
        -0.008,
        "m",
        "CoM height r_z of a drone standing on the board (stylus arm retracted); on the floor "
        "or the pad it stands as high above their surface",
    )
    floor_height_m: float = fld(
        -0.01,
        "m",
        "the room's floor, board frame (<= 0): the board (board.width_m x height_m around the "
        "origin) lies on it, raised by its thickness; elsewhere the drone stands on the floor",
    )
    pad_height_m: float = fld(
        0.0,
        "m",
        "top of a take-off pad under the start position, board frame (0 = no pad: the drone "
        "starts on the board or the floor)",
    )
    pad_size_m: float = fld(0.15, "m", "side of the square take-off pad")
    crash_tilt_deg: float = fld(75.0, "deg", "tilt beyond this is a crash (flipped)")
    crash_normal_force_N: float = fld(3.0, "N", "board normal force beyond this is a crash")
    crash_speed_mps: float = fld(1.5, "m/s", "hitting the floor faster than this is a crash")

    def __post_init__(self) -> None:
        """Refuse ground, pad and radio settings that cannot be."""
        if self.floor_height_m > 0:
            raise UserError("sim.floor_height_m must be <= 0: the board lies on the floor")
        if self.floor_height_m + self.floor_z_m < self.room_min_m[2]:
            raise UserError("sim.floor_height_m: a drone standing on the floor would be below "
                            "the room (sim.room_min_m z)")
        if self.pad_height_m != 0 and not self.floor_height_m < self.pad_height_m < self.room_max_m[2]:
            raise UserError("sim.pad_height_m must be above the floor and below the ceiling")
        if not self.pad_size_m > 0:
            raise UserError("sim.pad_size_m must be positive")
        for name in ("radio_uplink_pps", "radio_downlink_pps"):
            v = getattr(self, name)
            if not (v >= 0 and v < float("inf")):
                raise UserError(f"sim.{name} must be >= 0 (0 = no limit), got {v!r}")

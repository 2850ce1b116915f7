"""One configuration for every physical and tuning parameter: a named preset plus TOML overrides.

``load_config("cf21", "my.toml")`` returns a frozen :class:`Config`. A TOML file may name a preset
(``preset = "paper"``) and override any field by section, e.g. ``[model] magnet_pull_N = 0.05``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_args, get_type_hints

from magnasketch.config.battery import BatteryConfig
from magnasketch.config.drawing import BoardConfig, DrawingConfig
from magnasketch.config.flight import MAP_TERMS, FlightConfig
from magnasketch.config.model import PAPER_KT_N, ModelParams, MPCConfig
from magnasketch.config.paper import PaperConfig
from magnasketch.config.planning import PlanningConfig
from magnasketch.config.results import ResultsConfig
from magnasketch.config.sim import SimConfig
from magnasketch.errors import UserError

__all__ = [
    "Config",
    "ModelParams",
    "MPCConfig",
    "BoardConfig",
    "DrawingConfig",
    "PlanningConfig",
    "SimConfig",
    "FlightConfig",
    "PaperConfig",
    "ResultsConfig",
    "BatteryConfig",
    "PRESETS",
    "DEFAULT_PRESET",
    "load_config",
    "preset",
    "iter_fields",
    "override",
]


@dataclass(frozen=True)
class Config:
    """Everything Magnasketch needs to know, grouped by stage."""

    preset: str = "cf21"
    model: ModelParams = field(default_factory=ModelParams)
    mpc: MPCConfig = field(default_factory=MPCConfig)
    board: BoardConfig = field(default_factory=BoardConfig)
    drawing: DrawingConfig = field(default_factory=DrawingConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    flight: FlightConfig = field(default_factory=FlightConfig)
    paper: PaperConfig = field(default_factory=PaperConfig)
    results: ResultsConfig = field(default_factory=ResultsConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)

    @property
    def warnings(self) -> list[str]:
        """Physically impossible settings worth telling the user about."""
        out = []
        m = self.model
        if m.contact == "paper":
            f = m.mass_kg * m.gravity_mps2 + m.paper_magnet_force_N
            u = f / (4 * m.kt_N)
            out.append(
                f"preset uses the paper's constant {m.paper_magnet_force_N:g} N magnet: hover needs "
                f"u = {u:.2f} per motor, beyond what a Crazyflie can produce (u <= 1)"
            )
        return out


def _cf21() -> Config:
    return Config(preset="cf21")


def _cf21_free() -> Config:
    return Config(preset="cf21-free", model=ModelParams(contact="none"))


def _paper() -> Config:
    model = ModelParams(
        airframe_mass_kg=0.033885,
        airframe_inertia_kgm2=(1.66e-5, 1.66e-5, 2.93e-5),
        gravity_mps2=9.8,
        arm_length_m=0.046 / math.sqrt(2),
        kt_N=PAPER_KT_N,
        km_Nm=PAPER_KT_N * 0.0008,
        u_min=-1.686,
        u_max=5.6,
        payload_mass_kg=0.0,
        payload_com_m=(0.0, 0.0, 0.0),
        payload_inertia_kgm2=(0.0, 0.0, 0.0),
        contact="paper",
        paper_magnet_force_N=2.0,
        friction_mu=0.08,
        rotor_drag_kg_per_rad=0.0,  # its model has no aerodynamic drag
    )
    return Config(
        preset="paper",
        model=model,
        mpc=MPCConfig(horizon=75, linearization="hover", affine_correction=False, substeps=1),
        board=BoardConfig(width_m=0.50, height_m=0.35),  # the paper's shapes at full size
        planning=PlanningConfig(speed_mps=0.1, smoothing_s=0.0),  # its timing: no smoothing
    )


def _paper_free() -> Config:
    base = _paper()
    return dataclasses.replace(
        base, preset="paper-free", model=dataclasses.replace(base.model, contact="none")
    )


PRESETS: dict[str, tuple[Callable[[], Config], str]] = {
    "cf21": (
        _cf21,
        "Crazyflie 2.1 with firmware torque coefficient, [0, 1] motors, compliant stylus",
    ),
    "cf21-free": (_cf21_free, "cf21 in free flight: no stylus/board contact"),
    "paper": (_paper, "the paper's table: constant 2 N magnet, relaxed motor bounds, N = 75"),
    "paper-free": (_paper_free, "the paper's 'no magnet dynamics' model"),
}
DEFAULT_PRESET = "cf21"


def preset(name: str = DEFAULT_PRESET) -> Config:
    """The named preset, unmodified."""
    try:
        return PRESETS[name][0]()
    except KeyError:
        raise UserError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}") from None


def iter_fields(cfg: Config) -> Iterator[tuple[str, str, Any, str, str]]:
    """Yield (section, name, value, unit, doc) for every parameter."""
    for sec in dataclasses.fields(cfg):
        value = getattr(cfg, sec.name)
        if not dataclasses.is_dataclass(value):
            continue
        for f in dataclasses.fields(value):
            yield (
                sec.name,
                f.name,
                getattr(value, f.name),
                f.metadata.get("unit", ""),
                f.metadata.get("doc", ""),
            )


def _coerce(where: str, hint: Any, current: Any, raw: Any) -> Any:
    if isinstance(current, bool):
        if not isinstance(raw, bool):
            raise UserError(f"{where} must be true or false, got {raw!r}")
        return raw
    if isinstance(current, int) and not isinstance(current, bool):
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise UserError(f"{where} must be a whole number, got {raw!r}")
        return raw
    if isinstance(current, float):
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise UserError(f"{where} must be a number, got {raw!r}")
        if not math.isfinite(raw):
            raise UserError(f"{where} must be finite, got {raw!r}")
        return float(raw)
    if isinstance(current, str):
        if not isinstance(raw, str):
            raise UserError(f"{where} must be a string, got {raw!r}")
        return raw
    if isinstance(current, tuple):
        variable = get_args(hint)[-1:] == (Ellipsis,)  # tuple[float, ...]: any length
        if not isinstance(raw, list | tuple) or (len(raw) != len(current) and not variable):
            n = "" if variable else f"{len(current)} "
            raise UserError(f"{where} must be a list of {n}numbers, got {raw!r}")
        if variable:
            return tuple(_coerce(f"{where}[{i}]", None, 0.0, r) for i, r in enumerate(raw))
        return tuple(
            _coerce(f"{where}[{i}]", None, c, r)
            for i, (c, r) in enumerate(zip(current, raw, strict=True))
        )
    raise UserError(f"{where} cannot be set from a file")


def override(cfg: Config, values: dict[str, Any], source: str = "overrides") -> Config:
    """Return ``cfg`` with ``{section: {field: value}}`` applied, checking names and types."""
    sections = {f.name for f in dataclasses.fields(cfg)} - {"preset"}
    changes: dict[str, Any] = {}
    for sec, table in _moved(values).items():
        if sec == "preset":
            continue
        if sec not in sections:
            raise UserError(
                f"{source}: unknown section [{sec}]; known: {', '.join(sorted(sections))}"
            )
        if not isinstance(table, dict):
            raise UserError(f"{source}: [{sec}] must be a table of settings")
        current = getattr(cfg, sec)
        names = {f.name for f in dataclasses.fields(current)}
        hints = get_type_hints(type(current))
        new = {}
        for key, raw in table.items():
            if (sec, key) in RETIRED:
                continue
            if (sec, key) in RENAMED:
                key, raw = RENAMED[sec, key](raw)
            if key not in names:
                raise UserError(
                    f"{source}: unknown setting {sec}.{key}; see 'magnasketch config show'"
                )
            new[key] = _coerce(f"{source}: {sec}.{key}", hints.get(key), getattr(current, key), raw)
        changes[sec] = dataclasses.replace(current, **new)
    out = dataclasses.replace(cfg, **changes)
    _validate(out, source)
    return out


BOARD_CALIBRATIONS = ("grid", "origin", "none")

MOVED: dict[tuple[str, str], tuple[str, str]] = {
    ("sim", "seq_takeoff_height_m"): ("paper", "takeoff_height_m"),
    ("sim", "seq_takeoff_duration_s"): ("paper", "takeoff_duration_s"),
    ("sim", "seq_approach_height_m"): ("paper", "approach_height_m"),
    ("sim", "seq_goto_speed_mps"): ("paper", "goto_speed_mps"),
    ("sim", "seq_settle_s"): ("paper", "settle_s"),
    ("sim", "seq_hold_s"): ("paper", "hold_s"),
    ("sim", "seq_hold_height_m"): ("paper", "hold_height_m"),
    ("sim", "seq_land_duration_s"): ("paper", "land_duration_s"),
    ("sim", "hl_speed_mps"): ("paper", "waypoint_speed_mps"),
    ("sim", "hl_loop_overhead_s"): ("paper", "waypoint_overhead_s"),
    ("sim", "ll_loop_overhead_s"): ("paper", "setpoint_overhead_s"),
    ("sim", "controller"): ("paper", "controller"),
}
"""Settings that moved to another section: (section, old key) -> (section, new key)."""


def _old_name(sec: str, key: str) -> str:
    """The old ``section.key`` that :data:`MOVED` maps to ``sec.key``."""
    return next(f"{s}.{k}" for (s, k), new in MOVED.items() if new == (sec, key))


def _moved(values: dict[str, Any]) -> dict[str, Any]:
    """``values`` with the settings of :data:`MOVED` under their new section and name; a setting
    given under both names is refused."""
    out: dict[str, Any] = {}
    given: dict[tuple[str, str], tuple[str, str]] = {}
    for sec, table in values.items():
        if not isinstance(table, dict):
            out[sec] = table
            continue
        for key, raw in table.items():
            new_sec, new_key = MOVED.get((sec, key), (sec, key))
            if given.setdefault((new_sec, new_key), (sec, key)) != (sec, key):
                raise UserError(
                    f"{new_sec}.{new_key} is set twice (once under its old name "
                    f"{_old_name(new_sec, new_key)}): keep [{new_sec}] {new_key} only"
                )
            dest = out.setdefault(new_sec, {})
            if isinstance(dest, dict):
                dest[new_key] = raw
    return out


RENAMED: dict[tuple[str, str], Callable[[Any], tuple[str, Any]]] = {
    # a flag before it had three values; anything else stays an unknown setting
    ("sim", "board_calibrated"): lambda v: (
        ("board_calibration", "grid" if v else "none")
        if isinstance(v, bool)
        else ("board_calibrated", v)
    ),
    # a count of 100 Hz variance samples before the wait became a time on the position variances
    ("flight", "estimator_window"): lambda v: ("estimator_settle_s", max(1.0, 0.01 * float(v))),
}
"""Settings under an old name: (section, old key) -> value -> (new key, value)."""

RETIRED: frozenset[tuple[str, str]] = frozenset({
    ("flight", "handover_valid_ms"),  # notify-stop always sends 0 (firmware ignores it since 2022)
})
"""Settings that no longer exist: accepted in old files and ignored."""


def _validate(cfg: Config, source: str) -> None:
    m = cfg.model
    if m.contact not in ("compliant", "paper", "none"):
        raise UserError(
            f"{source}: model.contact must be 'compliant', 'paper' or 'none', got {m.contact!r}"
        )
    positive = [
        ("model.airframe_mass_kg", m.airframe_mass_kg),
        ("model.gravity_mps2", m.gravity_mps2),
        ("model.kt_N", m.kt_N),
        ("model.arm_length_m", m.arm_length_m),
        ("mpc.dt_s", cfg.mpc.dt_s),
        ("mpc.max_dev_position_m", cfg.mpc.max_dev_position_m),
        ("mpc.max_dev_u", cfg.mpc.max_dev_u),
        ("board.width_m", cfg.board.width_m),
        ("board.height_m", cfg.board.height_m),
        ("planning.dt_s", cfg.planning.dt_s),
        ("planning.speed_mps", cfg.planning.speed_mps),
        ("planning.accel_mps2", cfg.planning.accel_mps2),
    ]
    for name, v in positive:
        if not v > 0:
            raise UserError(f"{source}: {name} must be positive, got {v!r}")
    if min(m.airframe_inertia_kgm2) <= 0:
        raise UserError(f"{source}: model.airframe_inertia_kgm2 must be positive")
    if m.u_min >= m.u_max:
        raise UserError(f"{source}: model.u_min must be below model.u_max")
    if cfg.mpc.horizon < 2 or cfg.mpc.horizon > 500:
        raise UserError(f"{source}: mpc.horizon must be between 2 and 500, got {cfg.mpc.horizon}")
    if not 1 <= cfg.mpc.substeps <= 50:
        raise UserError(f"{source}: mpc.substeps must be between 1 and 50")
    if cfg.mpc.linearization not in ("reference", "hover"):
        raise UserError(f"{source}: mpc.linearization must be 'reference' or 'hover'")
    if cfg.sim.board_calibration not in BOARD_CALIBRATIONS:
        raise UserError(
            f"{source}: sim.board_calibration must be one of {', '.join(BOARD_CALIBRATIONS)}, "
            f"got {cfg.sim.board_calibration!r}"
        )
    lens = {len(r) for r in (cfg.flight.board_map_x_m, cfg.flight.board_map_y_m,
                             cfg.flight.board_map_z_m)}  # fmt: skip
    if len(lens) != 1 or lens.pop() not in MAP_TERMS:
        raise UserError(
            f"{source}: flight.board_map_x_m, _y_m and _z_m must all have 6 (quadratic) or 10 "
            "(cubic) coefficients: re-run calibrate-board to write them"
        )
    if not 2 <= cfg.flight.board_grid <= 7:
        raise UserError(
            f"{source}: flight.board_grid must be between 2 (corners) and 7, "
            f"got {cfg.flight.board_grid}"
        )
    if cfg.flight.setpoints not in ("compensated", "trajectory"):
        raise UserError(f"{source}: flight.setpoints must be 'compensated' or 'trajectory'")
    if cfg.flight.upload and cfg.flight.setpoints == "compensated":
        raise UserError(
            f"{source}: flight.upload needs flight.setpoints = 'trajectory': learned setpoints "
            "need hundreds of polynomial pieces and the trajectory memory holds 31"
        )
    if not 1e-6 <= cfg.flight.upload_tol_m <= 0.01:
        raise UserError(f"{source}: flight.upload_tol_m must be between 1e-6 and 0.01 m")
    for name, controller in (("flight", cfg.flight.controller), ("paper", cfg.paper.controller)):
        if controller not in ("pid", "mellinger"):
            raise UserError(f"{source}: {name}.controller must be 'pid' or 'mellinger'")
    for name, n, hi in (("mellinger_xy_gains", 4, (5.0, 1.0, 5.0, 2.0)),
                        ("mellinger_z_gains", 4, (5.0, 2.0, 5.0, 2.0)),
                        ("mellinger_att_gains", 2, (300000.0, 40000.0))):  # fmt: skip
        gains = getattr(cfg.flight, name)
        if gains and (len(gains) != n or not all(0 <= g <= h for g, h in zip(gains, hi, strict=False))):
            raise UserError(
                f"{source}: flight.{name} must be empty or {n} values, each between 0 and "
                f"{', '.join(f'{h:g}' for h in hi)}"
            )
    if not 0 <= cfg.flight.compensation_iterations <= 30:
        raise UserError(f"{source}: flight.compensation_iterations must be between 0 and 30")
    pc = cfg.paper
    for name, v in (("takeoff_duration_s", pc.takeoff_duration_s), ("goto_speed_mps",
                    pc.goto_speed_mps), ("land_duration_s", pc.land_duration_s),
                    ("waypoint_speed_mps", pc.waypoint_speed_mps)):  # fmt: skip
        if not v > 0:
            raise UserError(f"{source}: paper.{name} must be positive, got {v!r}")
    if not all(a < b for a, b in zip(cfg.sim.room_min_m, cfg.sim.room_max_m, strict=True)):
        raise UserError(f"{source}: sim.room_min_m must be below sim.room_max_m on every axis")
    if cfg.mpc.terminal not in ("lqr", "q"):
        raise UserError(f"{source}: mpc.terminal must be 'lqr' or 'q'")


def load_config(
    preset_name: str | None = None,
    toml_path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> Config:
    """Preset (explicit name, else the TOML's ``preset``, else cf21), then the TOML, then overrides."""
    data: dict[str, Any] = {}
    if toml_path is not None:
        p = Path(toml_path)
        if not p.is_file():
            raise UserError(f"config file {p} not found: give the path of a TOML file")
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise UserError(f"config file {p} is not valid TOML: {e}") from None
    name = preset_name or data.get("preset") or DEFAULT_PRESET
    if not isinstance(name, str):
        raise UserError(f"config file {toml_path}: preset must be a string")
    cfg = preset(name)
    if data:
        cfg = override(cfg, data, source=str(toml_path))
    if overrides:
        cfg = override(cfg, overrides)
    return cfg

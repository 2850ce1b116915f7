"""The perturbed drones of benchmarks/refine.py: each a TOML given to the virtual drone only."""

from __future__ import annotations

import json

DRONES: dict[str, dict] = {
    "nominal": {},
    "thrust-10%": {"sim": {"motor_thrust_poly_N": "x0.90"}},
    "thrust+10%": {"sim": {"motor_thrust_poly_N": "x1.10"}},
    "mass+10%": {"model": {"airframe_mass_kg": 0.033}},
    "mass-10%": {"model": {"airframe_mass_kg": 0.027}},
    "friction x2": {"model": {"friction_mu": 0.16}},
    "friction x0.5": {"model": {"friction_mu": 0.04}},
    "arm +50%": {"model": {"arm_k_vertical_Npm": 30.0, "arm_k_radial_Npm": 30.0}},
    "arm -50%": {"model": {"arm_k_vertical_Npm": 10.0, "arm_k_radial_Npm": 10.0}},
    "magnet +50%": {"model": {"magnet_pull_N": 0.045}},
    "magnet -50%": {"model": {"magnet_pull_N": 0.015}},
    "stylus 5 mm off": {"model": {"stylus_tip_m": [0.005, 0.0, -0.06]}},
    "estimate 10 ms": {"sim": {"estimate_delay_s": 0.010}},
    "estimate 20 ms": {"sim": {"estimate_delay_s": 0.020}},
    "motors x2 slower": {"sim": {"motor_tau_s": 0.030}},
    "latency 15 ms + 3 % loss": {"server": ["--delay-ms", "15", "--drop", "0.03"]},
    "lighthouse jitter x2": {"sim": {"lighthouse_jitter_m": "x2"}},
    "latency 20 ms + 3 % loss": {"server": ["--delay-ms", "20", "--drop", "0.03"]},
    "slippery": {"model": {"friction_mu": 0.04, "magnet_pull_N": 0.015, "arm_k_vertical_Npm": 30.0,
                           "arm_k_radial_Npm": 30.0, "stylus_tip_m": [0.005, 0.0, -0.06]}},
    "late": {"sim": {"estimate_delay_s": 0.020, "motor_tau_s": 0.030, "lighthouse_jitter_m": "x2"},
             "server": ["--delay-ms", "15", "--drop", "0.03"]},
    "weak+heavy+late": {"sim": {"motor_thrust_poly_N": "x0.93", "estimate_delay_s": 0.015},
                        "model": {"airframe_mass_kg": 0.0315}},
    "sticky": {"model": {"friction_mu": 0.16, "magnet_pull_N": 0.045, "arm_k_radial_Npm": 10.0}},
    "all at once": {"sim": {"motor_thrust_poly_N": "x0.95", "estimate_delay_s": 0.010,
                            "motor_tau_s": 0.030},
                    "model": {"airframe_mass_kg": 0.0315, "friction_mu": 0.12,
                              "stylus_tip_m": [0.005, 0.0, -0.06]},
                    "server": ["--delay-ms", "10", "--drop", "0.03"]},
}  # fmt: skip
"""The hidden drones: overrides of the server's configuration (``x0.90``: scale the default)."""


def hidden_toml(drone: dict) -> str:
    """The server's TOML for a drone of :data:`DRONES`."""
    from magnasketch.config import load_config

    base = load_config()
    lines = []
    for section in ("sim", "model"):
        if section not in drone:
            continue
        lines.append(f"[{section}]")
        for key, v in drone[section].items():
            if isinstance(v, str) and v.startswith("x"):
                cur = getattr(getattr(base, section), key)
                v = (
                    [float(v[1:]) * c for c in cur]
                    if isinstance(cur, tuple)
                    else float(v[1:]) * cur
                )
            lines.append(f"{key} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


DEFAULT = ("thrust-10%,thrust+10%,mass+10%,mass-10%,sticky,slippery,late,all at once")
"""The default set: thrust and mass alone (they decide the contact), and combinations that
together cover every other perturbation of :data:`DRONES`."""


def hidden_config(drone: dict, name: str):  # noqa: ANN201
    """The hidden drone as an in-process configuration: the server's latency and loss become
    ``sim.radio_latency_s`` / ``radio_loss``."""
    import tomllib

    from magnasketch.config import load_config, override

    hidden = override(load_config(), tomllib.loads(hidden_toml(drone)), name)
    srv = drone.get("server", [])
    extra = {}
    if "--delay-ms" in srv:
        extra["radio_latency_s"] = float(srv[srv.index("--delay-ms") + 1]) / 1000
    if "--drop" in srv:
        extra["radio_loss"] = float(srv[srv.index("--drop") + 1])
    return override(hidden, {"sim": extra}, name) if extra else hidden

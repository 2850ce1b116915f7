"""Results settings: analysis, plots, 3D replay and report."""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class ResultsConfig:
    """How flights are scored and shown."""

    spatial_percentile: float = fld(
        95.0, "%", "percentile of the spatial error reported with the mean"
    )
    max_lag_rows: int = fld(
        150, "rows", "largest estimate-behind-command shift searched for the lag"
    )
    histogram_bins: int = fld(40, "", "bins of the error histograms")
    figure_dpi: int = fld(110, "dpi", "resolution of report figures")
    replay_fps: float = fld(30.0, "Hz", "frame rate of the 3D replay animation")
    replay_max_frames: int = fld(
        1500, "", "the replay subsamples the log to at most this many frames"
    )
    replay_ink_chunks: int = fld(60, "", "ink appears in this many pieces as the replay plays")
    replay_source: str = fld("true", "", "positions the replay shows: 'true' (sim), 'est' or 'sp'")
    replay_drone: str = fld(
        "mesh", "", "drone drawn in the replay: 'mesh' (the paper's CAD) or 'simple'"
    )
    drone_arm_m: float = fld(0.046, "m", "centre-to-motor distance of the drawn quadrotor")
    stylus_length_m: float = fld(0.06, "m", "length of the drawn stylus arm below the body")
    ink_z_m: float = fld(0.0005, "m", "height above the board at which ink is drawn in the replay")


DEFAULT_RESULTS = ResultsConfig()

"""Plot functions: correct content from arrays and our objects, rendered by Agg to PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from magnasketch.model.attitude import euler_deg, normalized
from magnasketch.reference import read_reference
from magnasketch.results.flight_plots import flight_figures, plot_error_histograms
from magnasketch.results.plots import plot_control_effort, plot_history, trajectory_figures
from magnasketch.results.plotting import fig_to_png, interp_rows
from magnasketch.trajectory import read_trajectory

from . import synth

PNG = b"\x89PNG\r\n\x1a\n"


def test_interp_rows_onto_other_time_base() -> None:
    t = np.array([0.0, 1.0, 2.0])
    v = np.array([[0.0, 10.0], [1.0, 20.0], [2.0, 30.0]])
    np.testing.assert_allclose(interp_rows(np.array([0.5, 1.5]), t, v), [[0.5, 15], [1.5, 25]])


def test_trajectory_figures_on_the_papers_mpc_output(paper_dir: Path) -> None:
    traj = read_trajectory(paper_dir / "mpc_outputs" / "output_fig8FD_4board.csv")
    ref = read_reference(paper_dir / "waypoints" / "f8_FD_newstart.csv")
    figs = trajectory_figures(traj, ref, strokes=[ref.pos[:, :2]], hover_u=0.0, bounds=(-60, 60))
    assert set(figs) == {
        "position", "orientation", "velocity", "body rates", "xy path", "tracking error",
        "control effort",
    }  # fmt: skip
    ax = figs["position"].axes[0]
    traj_line, ref_line = ax.get_lines()[:2]
    np.testing.assert_allclose(traj_line.get_ydata(), traj.pos[:, 0])
    np.testing.assert_allclose(ref_line.get_ydata(), ref.pos[:, 0])
    # orientation against the reference's Euler angles, in degrees
    roll = figs["orientation"].axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(roll, euler_deg(normalized(traj.quat))[:, 0])
    # tracking error norm is |pos - ref| after interpolating the reference onto traj.t (mm)
    norm = figs["tracking error"].axes[0].get_lines()[3].get_ydata()
    want = 1000 * np.linalg.norm(traj.pos - interp_rows(traj.t, ref.t, ref.pos), axis=1)
    np.testing.assert_allclose(norm, want)
    png = fig_to_png(figs["xy path"], dpi=50)
    assert png.startswith(PNG) and len(png) > 5000


def test_control_effort_marks_hover_and_bounds() -> None:
    _, traj = synth.synthetic_reference_and_trajectory()
    fig = plot_control_effort(traj.t, traj.u, hover_u=0.55, bounds=(0.0, 1.0))
    ys = sorted({float(ln.get_ydata()[0]) for ln in fig.axes[0].get_lines()[4:]})
    assert ys == [0.0, 0.55, 1.0]
    assert [ln.get_label() for ln in fig.axes[0].get_lines()[:4]] == ["u1", "u2", "u3", "u4"]


def test_history_without_reference_has_one_line_per_axis() -> None:
    fig = plot_history(np.arange(5.0), np.ones((5, 2)), labels=("a", "b"), unit="m")
    assert len(fig.axes) == 2 and all(len(a.get_lines()) == 1 for a in fig.axes)


def test_error_histograms_report_means() -> None:
    e = np.tile([[0.004, -0.002, 0.001]], (100, 1))
    fig = plot_error_histograms(e, np.full(100, 0.003))
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[0].endswith("4.0 mm") and labels[2].endswith("1.0 mm")
    assert "mean 3.0 mm" in fig.axes[1].get_legend().get_texts()[0].get_text()


def test_flight_figures_from_a_log(tmp_path: Path) -> None:
    from PIL import Image

    log = synth.synthetic_log(tmp_path)
    img = np.full((60, 80, 3), 236, np.uint8)
    img[30, 10:70] = 40
    Image.fromarray(img).save(tmp_path / "ink.png")
    extent = (-0.2, 0.2, -0.15, 0.15)
    figs = flight_figures(
        log, strokes=synth.drawing().strokes, ink_png=tmp_path / "ink.png", ink_extent_m=extent
    )
    assert list(figs) == ["ink", "error histograms", "z and force"]
    np.testing.assert_allclose(figs["ink"].axes[0].images[0].get_extent(), [-20, 20, -15, 15])
    zf = figs["z and force"]
    assert len(zf.axes) == 2  # the force subplot exists because the log has forces
    np.testing.assert_allclose(np.nanmax(zf.axes[1].get_lines()[0].get_ydata()), 50.0)
    for f in figs.values():
        assert fig_to_png(f, dpi=40).startswith(PNG)


def test_missing_ink_image_is_a_user_error(tmp_path: Path) -> None:
    from magnasketch.errors import UserError
    from magnasketch.results.flight_plots import plot_ink_over_strokes

    with pytest.raises(UserError, match="not found"):
        plot_ink_over_strokes(tmp_path / "nope.png", (0, 1, 0, 1))


def test_ink_side_by_side_shares_limits(tmp_path: Path) -> None:
    from PIL import Image

    from magnasketch.results.flight_plots import plot_ink_side_by_side

    Image.fromarray(np.full((10, 10, 3), 200, np.uint8)).save(tmp_path / "a.png")
    inks = {
        "HL": (tmp_path / "a.png", (-0.2, 0.2, -0.15, 0.15)),
        "MPC": ((tmp_path / "a.png").read_bytes(), (-0.25, 0.2, -0.15, 0.2)),
        "ours": (tmp_path / "a.png", (-0.2, 0.2, -0.15, 0.15)),
    }
    fig = plot_ink_side_by_side(inks, synth.drawing().strokes, cols=2)
    shown = [ax for ax in fig.axes if ax.images]
    assert [ax.get_title() for ax in shown] == ["HL", "MPC", "ours"]
    for ax in shown:
        np.testing.assert_allclose(ax.get_xlim(), (-25, 20))
        np.testing.assert_allclose(ax.get_ylim(), (-15, 20))
    assert not fig.axes[3].axison  # the empty fourth panel is hidden

"""Text beyond ASCII: accented Latin letters are composed (Hershey letter + accent strokes),
other characters come from the fallback font, and what no font has is refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.drawing import load_drawing_notes
from magnasketch.drawing.text import hershey_strokes
from magnasketch.errors import UserError

CFG = load_config()


def _raw(text: str) -> tuple[list[np.ndarray], list[str]]:
    notes: list[str] = []
    strokes, _ = hershey_strokes(text, "futural", notes)
    return strokes, notes


def test_accents_add_marks_above_the_base_letter() -> None:
    plain, _ = _raw("u")
    umlaut, notes = _raw("ü")
    assert not notes
    assert len(umlaut) == len(plain) + 2  # the u's strokes and two dots
    extra = [s for s in umlaut if not any(s.shape == p.shape and np.allclose(s, p) for p in plain)]
    u_top = min(float(p[:, 1].min()) for p in plain)  # y down: smaller is higher
    assert len(extra) == 2 and all(float(s[:, 1].max()) < u_top for s in extra)
    # the two dots sit either side of the letter's centre
    allu = np.concatenate(plain)[:, 0]
    u_mid = (allu.min() + allu.max()) / 2
    xs = sorted(float(s[:, 0].mean()) for s in extra)
    assert xs[0] < u_mid < xs[1]


def test_cedilla_hangs_below_the_baseline_and_i_loses_its_dot() -> None:
    c, _ = _raw("c")
    cc, _ = _raw("ç")
    assert len(cc) == len(c) + 1
    assert float(np.concatenate(cc)[:, 1].max()) > float(np.concatenate(c)[:, 1].max()) + 2
    i, _ = _raw("i")
    ii, _ = _raw("í")
    assert len(ii) == len(i)  # dot replaced by the acute


def test_grusse_draws_every_letter_and_names_the_fallback() -> None:
    d, notes = load_drawing_notes("text:Grüße ✓", CFG, merge_tolerance_m=0.0, fit="none")
    ascii_only, _ = load_drawing_notes("text:Gre", CFG, merge_tolerance_m=0.0, fit="none")
    assert len(d.strokes) >= len(ascii_only.strokes) + 2 + 2  # u + dots, ß, ✓ at least
    assert len(notes) == 1 and "'ß'" in notes[0] and "'✓'" in notes[0] and "DejaVu" in notes[0]
    # the check mark is drawn to the right of the word, at about letter height
    allp = np.concatenate(d.strokes)
    w = np.ptp(allp[:, 0])
    assert w > 1.5 * np.ptp(np.concatenate(ascii_only.strokes)[:, 0])


def test_characters_no_font_has_are_refused_by_name() -> None:
    with pytest.raises(UserError, match="'日' '本'") as e:
        load_drawing_notes("text:a日本", CFG)
    assert "\n" not in str(e.value)


def test_skeleton_mode_refuses_what_its_font_lacks() -> None:
    with pytest.raises(UserError, match="'✓'"):
        load_drawing_notes("text:ok ✓", CFG, text_mode="skeleton")

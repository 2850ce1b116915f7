"""Merging touching strokes and ordering strokes to cut pen-up travel."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from magnasketch.drawing.geometry import simplify, total_length
from magnasketch.drawing.ordering import merge_strokes, order_strokes, pen_up_length

from .helpers import same_up_to_direction


def _random_segments(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-0.2, 0.2, (2, 2)) for _ in range(n)]


def test_merge_joins_chains_reversing_as_needed_and_keeps_loops_and_loners() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[2.0, 0.0], [1.0, 0.0]])  # drawn backwards relative to a
    c = np.array([[2.0, 0.0], [2.0, 1.0]])
    far = np.array([[5.0, 5.0], [6.0, 6.0]])
    loop = np.array([[0.0, 3.0], [1.0, 3.0], [1.0, 4.0], [0.0, 3.0]])
    out = merge_strokes([a, b, far, c, loop], tol=1e-6)
    assert len(out) == 3
    chain = next(s for s in out if len(s) == 4 and not np.allclose(s[0], s[-1]))
    assert same_up_to_direction(chain, np.array([[0, 0], [1, 0], [2, 0], [2, 1.0]]))
    assert any(np.array_equal(s, far) for s in out)
    assert any(np.array_equal(s, loop) for s in out)


def test_merge_respects_tolerance() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[1.001, 0.0], [2.0, 0.0]])
    assert len(merge_strokes([a, b], tol=1e-4)) == 2
    assert len(merge_strokes([a, b], tol=2e-3)) == 1


def test_two_opt_beats_greedy_beats_input_order_on_random_segments() -> None:
    strokes = _random_segments(400, seed=3)
    none = pen_up_length(order_strokes(strokes, (0, 0), "none"), (0, 0))
    greedy = pen_up_length(order_strokes(strokes, (0, 0), "greedy"), (0, 0))
    two = pen_up_length(order_strokes(strokes, (0, 0), "2opt"), (0, 0))
    assert greedy < 0.2 * none
    assert two < 0.92 * greedy


def test_order_starts_near_the_given_start_point() -> None:
    strokes = _random_segments(50, seed=5)
    corner = (-0.2, -0.2)
    first = order_strokes(strokes, corner)[0][0]
    ends = np.concatenate([[s[0], s[-1]] for s in strokes])
    nearest = np.linalg.norm(ends - corner, axis=1).min()
    assert np.linalg.norm(first - corner) <= nearest + 0.05


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=2, max_size=5),
        min_size=1,
        max_size=30,
    ),
    st.sampled_from(["2opt", "greedy"]),
)
def test_ordering_is_a_permutation_with_reversals(raw, method) -> None:
    strokes = [np.array(s, dtype=float) for s in raw]
    out = order_strokes(strokes, (0.0, 0.0), method)
    assert len(out) == len(strokes)
    unused = list(range(len(strokes)))
    for s in out:
        k = next(i for i in unused if same_up_to_direction(s, strokes[i], 0.0))
        unused.remove(k)
    assert total_length(out) == total_length(strokes) or np.isclose(
        total_length(out), total_length(strokes)
    )
    greedy = order_strokes(strokes, (0.0, 0.0), "greedy")
    assert pen_up_length(out, (0, 0)) <= pen_up_length(greedy, (0, 0)) + 1e-9


def test_simplify_drops_collinear_points_and_keeps_corners() -> None:
    p = np.array([[0, 0], [1, 0.0001], [2, 0], [2, 1], [2, 2.0]])
    assert np.array_equal(simplify(p, 0.01), np.array([[0, 0], [2, 0], [2, 2.0]]))
    assert len(simplify(p, 0.0)) == 5


def test_kdtree_greedy_matches_the_dense_kernel() -> None:
    from magnasketch.drawing import _kernels
    from magnasketch.drawing.ordering import _greedy_kdtree

    rng = np.random.default_rng(7)
    starts, ends = rng.uniform(-1, 1, (300, 2)), rng.uniform(-1, 1, (300, 2))
    p0 = np.array([0.3, -0.2])
    a = _kernels.greedy_order(starts, ends, p0)
    b = _greedy_kdtree(starts, ends, p0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_or_opt_delta_matches_the_travel_it_saves() -> None:
    from magnasketch.drawing import _kernels

    rng = np.random.default_rng(11)
    n = 12
    p0 = np.array([0.0, 0.0])

    def travel(A, B):
        return np.linalg.norm(A[0] - p0) + np.linalg.norm(A[1:] - B[:-1], axis=1).sum()

    for _ in range(300):
        A, B = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 2))
        ids, flipped, pos = np.arange(n), np.zeros(n, bool), np.arange(n)
        L = int(rng.integers(1, 4))
        i = int(rng.integers(0, n - L + 1))
        j = int(rng.choice([j for j in range(-1, n) if not i - 1 <= j <= i + L - 1]))
        rev = bool(rng.integers(0, 2))
        before = travel(A, B)
        delta = _kernels.or_delta(A, B, p0, n, i, L, j, rev)
        blocks = [(A[k].copy(), B[k].copy()) for k in range(i, i + L)]
        _kernels.or_apply(A, B, ids, flipped, pos, i, L, j, rev)
        assert travel(A, B) - before == pytest.approx(delta, abs=1e-9)
        # the block is contiguous where it went, in the requested direction
        at = int(pos[i])
        if rev:
            assert np.allclose(A[at], blocks[0][1]) and pos[i + L - 1] == at - L + 1
        else:
            assert np.allclose(A[at], blocks[0][0]) and pos[i + L - 1] == at + L - 1
        assert sorted(ids.tolist()) == list(range(n))

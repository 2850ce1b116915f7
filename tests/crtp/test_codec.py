"""The server decodes exactly what stock cflib encodes."""

from __future__ import annotations

import struct

import numpy as np
from cflib.crazyflie.commander import Commander
from cflib.crazyflie.high_level_commander import HighLevelCommander
from cflib.utils.encoding import compress_quaternion

from magnasketch.crtp.codec import (
    compress_quat,
    decode_full_state,
    decompress_quat,
    encode_full_state,
    header,
    quantize_full_state,
    split_header,
)


class _FakeCf:
    def __init__(self) -> None:
        self.sent = []
        self.platform = self

    def get_protocol_version(self) -> int:
        return 10

    def send_packet(self, pk) -> None:  # noqa: ANN001
        self.sent.append(pk)


def test_full_state_matches_cflib_packet() -> None:
    cf = _FakeCf()
    rng = np.random.default_rng(3)
    for _ in range(50):
        pos, vel, acc = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        rates = rng.uniform(-3, 3, 3)
        Commander(cf).send_full_state_setpoint(pos, vel, acc, q, *rates)
        pk = cf.sent[-1]
        assert split_header(pk.header) == (7, 0)
        assert bytes(pk.data) == encode_full_state(pos, vel, acc, q, rates)
        p2, v2, a2, q2, r2 = decode_full_state(bytes(pk.data))
        np.testing.assert_allclose(p2, pos, atol=1e-3)  # int16 of mm, truncated
        np.testing.assert_allclose(r2, rates, atol=1e-3)  # rad/s -> mrad/s
        assert abs(abs(float(np.dot(q2, q))) - 1.0) < 1e-4  # same rotation
        assert compress_quat(q) == compress_quaternion(q)


def test_quantize_truncates_like_the_radio() -> None:
    p, *_ = quantize_full_state(np.array([0.0019, -0.0019, 1.2345]), np.zeros(3), np.zeros(3),
                                np.array([0, 0, 0, 1.0]), np.zeros(3))  # fmt: skip
    np.testing.assert_allclose(p, [0.001, -0.001, 1.234])
    np.testing.assert_allclose(
        decompress_quat(compress_quat(np.array([0, 0, 0, 1.0]))), [0, 0, 0, 1]
    )


def test_high_level_packets_layout() -> None:
    cf = _FakeCf()
    HighLevelCommander(cf).go_to(0.1, -0.2, 0.3, 0.5, 2.0)
    pk = cf.sent[-1]
    assert pk.header == header(8, 0)
    assert struct.unpack("<BBBBfffff", bytes(pk.data))[4:] == struct.unpack(
        "<fffff", struct.pack("<fffff", 0.1, -0.2, 0.3, 0.5, 2.0)
    )

"""CRTP wire formats the virtual Crazyflie understands (learned from cflib and the firmware).

A CRTP packet is one header byte ``port << 4 | 0x0C | channel`` followed by up to 30 data bytes; over
UDP each datagram is one packet. Full-state setpoints carry int16 of mm, mm/s, mm/s^2 (truncated) and
a 32-bit "smallest three" compressed quaternion [x, y, z, w]; body rates are int16 of mrad/s.
Supervisor (port 9), platform (13) and link (15) formats are in :mod:`magnasketch.crtp.server`.
"""

from __future__ import annotations

import math
import struct

import numpy as np

PORT_CONSOLE = 0x0
PORT_PARAM = 0x2
PORT_COMMANDER = 0x3
PORT_MEM = 0x4
PORT_LOG = 0x5
PORT_LOCALIZATION = 0x6
PORT_GENERIC = 0x7
PORT_HL = 0x8
PORT_SUPERVISOR = 0x9
PORT_PLATFORM = 0xD
PORT_LINK = 0xF

MAX_DATA = 30


def header(port: int, channel: int) -> int:
    """The CRTP header byte for ``port`` and ``channel`` (the two legacy bits set)."""
    return ((port & 0xF) << 4) | 0x0C | (channel & 0x3)


def split_header(h: int) -> tuple[int, int]:
    """(port, channel) of a header byte."""
    return (h >> 4) & 0xF, h & 0x3


INT16_MIN, INT16_MAX = -32768, 32767


def _mm(v: float) -> int:
    # cflib converts with int(v * 1000): truncation toward zero, then int16 packing (clipped
    # here: struct would refuse a value out of range)
    return min(max(int(v * 1000), INT16_MIN), INT16_MAX)


def compress_quat(q_xyzw: np.ndarray) -> int:
    """Smallest-three compression: 2 bits index of the largest, 3 x (sign bit + 9 bits)."""
    q = np.asarray(q_xyzw, float)
    q = q / np.linalg.norm(q)
    big = int(np.argmax(np.abs(q)))
    neg = q[big] < 0
    comp = big
    for i in range(4):
        if i == big:
            continue
        sign = int((q[i] < 0) ^ neg)
        mag = int(511 * abs(q[i]) * math.sqrt(2) + 0.5)
        comp = (comp << 10) | (sign << 9) | mag
    return comp


def decompress_quat(comp: int) -> np.ndarray:
    """Inverse of :func:`compress_quat`: [x, y, z, w], unit norm."""
    q = np.zeros(4)
    big = comp >> 30
    ss = 0.0
    for i in (3, 2, 1, 0):
        if i == big:
            continue
        mag = comp & 511
        sign = (comp >> 9) & 1
        comp >>= 10
        q[i] = mag / 511 / math.sqrt(2) * (-1 if sign else 1)
        ss += q[i] ** 2
    q[big] = math.sqrt(max(0.0, 1.0 - ss))
    return q


FULL_STATE_FMT = "<BhhhhhhhhhIhhh"
TYPE_STOP, TYPE_FULL_STATE, TYPE_POSITION = 0, 6, 7


def encode_full_state(
    pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, q_xyzw: np.ndarray, rates: np.ndarray
) -> bytes:
    """The generic-commander payload of a full-state setpoint (SI in; rates rad/s)."""
    vals = [_mm(v) for v in (*pos, *vel, *acc)]
    r = [_mm(v) for v in rates]
    return struct.pack(FULL_STATE_FMT, TYPE_FULL_STATE, *vals, compress_quat(q_xyzw), *r)


def decode_full_state(data: bytes) -> tuple[np.ndarray, ...]:
    """(pos, vel, acc, quat_xyzw, rates) from a full-state payload, SI units (rates rad/s)."""
    f = struct.unpack(FULL_STATE_FMT, bytes(data[: struct.calcsize(FULL_STATE_FMT)]))
    v = np.array(f[1:10], float) / 1000.0
    return v[0:3], v[3:6], v[6:9], decompress_quat(f[10]), np.array(f[11:14], float) / 1000.0


def quantize_full_state(
    pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, q_xyzw: np.ndarray, rates: np.ndarray
) -> tuple[np.ndarray, ...]:
    """What the firmware decodes from cflib's ``send_full_state_setpoint`` for these values:
    position, velocity, acceleration and body rates as int16 of mm, mm/s, mm/s^2 and mrad/s
    (``int(v * 1000)``: truncated toward zero, clipped to the int16 range), the quaternion through
    the 32-bit smallest-three compression (encode, then decode)."""
    return decode_full_state(encode_full_state(pos, vel, acc, q_xyzw, rates))

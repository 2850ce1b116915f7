"""The log and parameter services of the virtual Crazyflie (CRTP ports 5 and 2, TOC protocol v2)."""

from __future__ import annotations

import errno
import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from magnasketch.crtp.codec import MAX_DATA, PORT_LOG, PORT_PARAM
from magnasketch.crtp.record import Received
from magnasketch.crtp.toc import (
    LOG_PACK,
    LOG_VARS,
    PARAM_PACK,
    PARAM_RO,
    PARAM_VARS,
    log_values,
    pack_value,
    toc_crc,
    toc_entry,
)

if TYPE_CHECKING:
    from magnasketch.crtp.server import VirtualCrazyflieServer

CMD_TOC_ITEM_V2, CMD_TOC_INFO_V2 = 2, 3
LOG_CREATE, LOG_APPEND, LOG_DELETE, LOG_START, LOG_STOP, LOG_RESET = 0, 1, 2, 3, 4, 5
LOG_CREATE_V2, LOG_APPEND_V2 = 6, 7


@dataclass
class LogBlock:
    """A log block: variables (TOC index, fetch type), period (s), next due time (sim s)."""

    vars: list[tuple[int, int]] = field(default_factory=list)
    period_s: float = 0.1
    started: bool = False
    next_s: float = 0.0

    def size(self) -> int:
        return sum(struct.calcsize(LOG_PACK[t]) for _, t in self.vars)


def _toc_reply(port: int, srv: VirtualCrazyflieServer, data: bytes, entries: list[bytes]) -> None:
    if not data:
        return
    if data[0] == CMD_TOC_INFO_V2:
        names = [e.hex() for e in entries]
        info = struct.pack("<BHIBB", CMD_TOC_INFO_V2, len(entries), toc_crc(names), 16, 128)
        srv.send(port, 0, info)
    elif data[0] == CMD_TOC_ITEM_V2 and len(data) >= 3:
        idx = data[1] | (data[2] << 8)
        if idx < len(entries):
            srv.send(port, 0, bytes([CMD_TOC_ITEM_V2, data[1], data[2]]) + entries[idx])


class LogService:
    """Log TOC, block create/append/start/stop/delete/reset, periodic log data."""

    def __init__(self, srv: VirtualCrazyflieServer) -> None:
        self.srv = srv
        self.entries = [toc_entry(n, t) for n, t in LOG_VARS]
        self.blocks: dict[int, LogBlock] = {}

    def handle(self, ch: int, data: bytes) -> None:
        """One packet on the log port."""
        if ch == 0:
            _toc_reply(PORT_LOG, self.srv, data, self.entries)
        elif ch == 1 and data:
            self._settings(data)

    def _reply(self, cmd: int, block_id: int, err: int = 0) -> None:
        self.srv.send(PORT_LOG, 1, bytes([cmd, block_id, err]))

    def _settings(self, data: bytes) -> None:
        cmd = data[0]
        bid = data[1] if len(data) > 1 else 0
        with self.srv._lock:
            if cmd == LOG_RESET:
                self.blocks.clear()
                self._reply(cmd, 0)
            elif cmd in (LOG_CREATE_V2, LOG_APPEND_V2):
                if cmd == LOG_CREATE_V2 and bid in self.blocks:
                    self._reply(cmd, bid, errno.EEXIST)
                    return
                if cmd == LOG_APPEND_V2 and bid not in self.blocks:
                    self._reply(cmd, bid, errno.ENOENT)
                    return
                block = self.blocks.setdefault(bid, LogBlock())
                body = data[2:]
                new: list[tuple[int, int]] = []
                for k in range(0, len(body) - 2, 3):
                    fetch = body[k] & 0x0F
                    idx = body[k + 1] | (body[k + 2] << 8)
                    if idx >= len(LOG_VARS) or fetch not in LOG_PACK:
                        if cmd == LOG_CREATE_V2:
                            del self.blocks[bid]
                        self._reply(cmd, bid, errno.ENOENT)
                        return
                    new.append((idx, fetch))
                block.vars.extend(new)
                if block.size() > MAX_DATA - 4:
                    block.vars = block.vars[: len(block.vars) - len(new)]
                    self._reply(cmd, bid, errno.E2BIG)
                    return
                self._reply(cmd, bid)
            elif cmd == LOG_START and len(data) >= 3:
                block = self.blocks.get(bid)
                if block is None:
                    self._reply(cmd, bid, errno.ENOENT)
                    return
                block.period_s = max(data[2], 1) * 0.01
                block.started = True
                block.next_s = self.srv.sim_time()
                self._reply(cmd, bid)
            elif cmd == LOG_STOP:
                if bid in self.blocks:
                    self.blocks[bid].started = False
                self._reply(cmd, bid, 0 if bid in self.blocks else errno.ENOENT)
            elif cmd == LOG_DELETE:
                self.blocks.pop(bid, None)
                self._reply(cmd, bid)

    def emit_due(self) -> None:
        """Send every started block whose period has come (called by the simulation thread)."""
        srv = self.srv
        out = []
        with srv._lock:
            t = srv.sim_time()
            due = [(bid, b) for bid, b in self.blocks.items() if b.started and b.next_s <= t]
            if not due:
                return
            values = log_values(srv.vehicle, srv.board, srv.airborne())
            ms = int(t * 1000) & 0xFFFFFF
            client = srv._client  # the blocks belong to this client, even if another connects now
            for bid, b in due:
                payload = bytes([bid, ms & 0xFF, (ms >> 8) & 0xFF, ms >> 16])
                for idx, fetch in b.vars:
                    payload += pack_value(LOG_PACK[fetch], values[LOG_VARS[idx][0]])
                out.append(payload)
                b.next_s += b.period_s
                if b.next_s < t:  # fell behind: do not burst
                    b.next_s = t + b.period_s
        for payload in out:
            srv.send(PORT_LOG, 2, payload, droppable=True, to=client)


class ParamService:
    """Parameter TOC, read and write (protocol v2: 16-bit ids)."""

    def __init__(self, srv: VirtualCrazyflieServer) -> None:
        self.srv = srv
        self.entries = [
            toc_entry(p.name, p.ctype | (PARAM_RO if p.readonly else 0)) for p in PARAM_VARS
        ]
        self.values = {"sim.virtual": 1.0}

    def value(self, i: int) -> float:
        p = PARAM_VARS[i]
        if p.vehicle:
            try:
                return float(self.srv.vehicle.get_param(p.name))
            except (KeyError, AttributeError):
                return self.values.get(p.name, 0.0)
        return self.values.get(p.name, 0.0)

    def handle(self, ch: int, data: bytes) -> None:
        """One packet on the parameter port."""
        srv = self.srv
        if ch == 0:
            _toc_reply(PORT_PARAM, srv, data, self.entries)
            return
        if len(data) < 2:
            return
        idx = data[0] | (data[1] << 8)
        if idx >= len(PARAM_VARS):
            return
        p = PARAM_VARS[idx]
        pack = PARAM_PACK[p.ctype]
        with srv._lock:
            if ch == 1:  # read: id, status, value
                srv.send(PORT_PARAM, 1, data[:2] + b"\0" + pack_value(pack, self.value(idx)))
            elif ch == 2 and not p.readonly:  # write: id, value; answered with the new value
                (v,) = struct.unpack(pack, bytes(data[2 : 2 + struct.calcsize(pack)]))
                if p.vehicle:
                    srv.vehicle.set_param(p.name, v)
                self.values[p.name] = float(v)
                srv.record.add(
                    Received(srv.sim_time(), "param", (p.name, float(v)), srv.airborne())
                )
                srv.send(PORT_PARAM, 2, data[:2] + pack_value(pack, self.value(idx)))

"""The log service of the virtual Crazyflie (CRTP port 5, TOC protocol v2).

The TOC is :data:`magnasketch.crtp.toc.LOG_VARS` (the firmware's log variables and ``sim.*``);
the values of the variables a due block holds come from :mod:`magnasketch.crtp.firmware_log`.
Log data packets go out through the server's transmit queue as ``log`` packets: one that finds the
queue full is dropped and counted (``srv.log_dropped``), as the firmware's log task does.
"""

from __future__ import annotations

import errno
import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from magnasketch.crtp.codec import MAX_DATA, PORT_LOG
from magnasketch.crtp.firmware_log import log_values
from magnasketch.crtp.toc import LOG_PACK, LOG_VARS, pack_value, toc_crc, toc_entry, toc_reply

if TYPE_CHECKING:
    from magnasketch.crtp.server import VirtualCrazyflieServer

LOG_CREATE, LOG_APPEND, LOG_DELETE, LOG_START, LOG_STOP, LOG_RESET = 0, 1, 2, 3, 4, 5
LOG_CREATE_V2, LOG_APPEND_V2 = 6, 7
MAX_CATCH_UP = 10
"""Periods a late log block still sends (with their own timestamps) before it skips ahead."""


@dataclass
class LogBlock:
    """A log block: variables (TOC index, fetch type), period (s), next due time (sim s)."""

    vars: list[tuple[int, int]] = field(default_factory=list)
    period_s: float = 0.1
    started: bool = False
    next_s: float = 0.0

    def size(self) -> int:
        return sum(struct.calcsize(LOG_PACK[t]) for _, t in self.vars)


class LogService:
    """Log TOC, block create/append/start/stop/delete/reset, periodic log data."""

    def __init__(self, srv: VirtualCrazyflieServer) -> None:
        self.srv = srv
        self.entries = [toc_entry(n, t) for n, t in LOG_VARS]
        self.crc = toc_crc(self.entries)
        self.blocks: dict[int, LogBlock] = {}
        self.sent = 0  # log data packets the log task produced (queued, dropped or lost)

    def handle(self, ch: int, data: bytes) -> None:
        """One packet on the log port."""
        if ch == 0:
            toc_reply(PORT_LOG, self.srv, data, self.entries, self.crc)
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
        """Send every started block whose period has come (called by the simulation thread).
        Each packet carries its period's own timestamp, as the firmware's log timer does; a block
        more than ``MAX_CATCH_UP`` periods behind skips ahead (a gap the client sees as loss)."""
        srv = self.srv
        out = []
        with srv._lock:
            t = srv.sim_time()
            due = [(bid, b) for bid, b in self.blocks.items() if b.started and b.next_s <= t]
            if not due:
                return
            names = {LOG_VARS[idx][0] for _, b in due for idx, _ in b.vars}
            loc = srv.localization.log_values
            values = log_values(srv.vehicle, srv.board, srv.airborne(), names,
                                {"ext_pos": loc, "locSrv": loc, "locSrvZ": loc})  # fmt: skip
            client = srv._client  # the blocks belong to this client, even if another connects now
            for bid, b in due:
                if t - b.next_s > MAX_CATCH_UP * b.period_s:
                    b.next_s = t - (t - b.next_s) % b.period_s
                while b.next_s <= t:
                    ms = int(round(b.next_s * 1000)) & 0xFFFFFF
                    payload = bytes([bid, ms & 0xFF, (ms >> 8) & 0xFF, ms >> 16])
                    for idx, fetch in b.vars:
                        payload += pack_value(LOG_PACK[fetch], values[LOG_VARS[idx][0]])
                    out.append(payload)
                    b.next_s += b.period_s
        for payload in out:
            self.sent += 1
            srv.send(PORT_LOG, 2, payload, droppable=True, to=client, log=True)

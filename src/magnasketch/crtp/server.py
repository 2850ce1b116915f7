"""``sim-server``: a virtual Crazyflie that stock cflib connects to at ``udp://HOST:PORT``.

One UDP datagram is one CRTP packet (header byte + up to 30 bytes), as cflib's UDP driver expects;
a longer datagram, which no radio can carry, is dropped (:attr:`VirtualCrazyflieServer.bad`). A
receive thread hands the packets to the radio's uplink (:mod:`magnasketch.crtp.uplink`: one packet
per 2 ms slot, ``sim.radio_uplink_pps``), which delivers them to the link, platform, log,
parameter, memory, supervisor and localization services and the commander ports; a packet a
service fails on is counted (:attr:`VirtualCrazyflieServer.handler_errors`) and the server goes
on. A simulation thread advances the vehicle in real time and streams the started log blocks.
Everything the drone sends goes through its transmit queue and the radio's downlink rate
(:mod:`magnasketch.crtp.downlink`; log packets beyond the queue are dropped,
:attr:`VirtualCrazyflieServer.log_dropped`). The connect handshake (TOC and parameter downloads,
:func:`magnasketch.crtp.toc.is_handshake`) skips both radio budgets and the ``delay_s`` fault
unless ``sim.radio_limit_handshake`` is set. Commands arrive in the positioning (world) frame and
are turned into the vehicle's board frame with the server's :class:`BoardPose`. Every command is
kept in :attr:`VirtualCrazyflieServer.record`. Faults for tests: ``drop`` (probability of losing a
streamed setpoint or log packet), ``delay_s`` (latency added each way), :meth:`kill` (go silent at
once). With an output folder every flight is also recorded from the simulator's truth into
``out_dir/flight_NNN/`` (:mod:`magnasketch.crtp.flight_recorder`; ``strokes``: a strokes.svg to
score each flight against).

Protocol version 12: the supervisor and platform ports are answered as the firmware does
(:mod:`magnasketch.crtp.supervisor_port`), the localization port fuses external positions
(:mod:`magnasketch.crtp.localization`), cflib's ``PowerSwitch`` reboots or powers down the drone
(:mod:`magnasketch.crtp.power`; ``reboot()``: supervisor unlocked, log blocks gone, parameters
back to their defaults and stored values).
"""

from __future__ import annotations

import heapq
import itertools
import random
import socket
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from magnasketch.board import BoardPose
from magnasketch.crtp.codec import (
    PORT_GENERIC,
    PORT_HL,
    PORT_LINK,
    PORT_LOG,
    PORT_MEM,
    PORT_PARAM,
    PORT_PLATFORM,
    PORT_SUPERVISOR,
    header,
    split_header,
)
from magnasketch.crtp.downlink import Downlink
from magnasketch.crtp.flight_recorder import FlightRecorder
from magnasketch.crtp.handlers import CommandHandler
from magnasketch.crtp.localization import LocalizationService
from magnasketch.crtp.logservice import LogService
from magnasketch.crtp.memory import MemoryService
from magnasketch.crtp.paramservice import ParamService
from magnasketch.crtp.power import ALL_OFF, BOOTLOADER_MAGIC, ON, STM_OFF, power_command
from magnasketch.crtp.record import CommandRecord
from magnasketch.crtp.supervisor_port import SupervisorPort
from magnasketch.crtp.toc import is_handshake
from magnasketch.crtp.uplink import Uplink, receive_stamped, stamp_arrivals

if TYPE_CHECKING:
    from magnasketch.firmware.interface import Vehicle

DEFAULT_PORT = 19850
PROTOCOL_VERSION = 12
AIRBORNE_M = 0.003
MAX_PACKET = 31
"""A CRTP packet: header byte + up to 30 bytes (``CRTP_MAX_DATA_SIZE``)."""
_SOURCE = b"Bitcraze Crazyflie".ljust(30, b"\0")


class VirtualCrazyflieServer:
    """Serve ``vehicle`` over CRTP/UDP. Use as a context manager.

    ``downlink_pps`` / ``tx_queue`` / ``uplink_pps`` / ``limit_handshake`` default to the
    vehicle's ``sim.radio_downlink_pps``, ``sim.radio_tx_queue``, ``sim.radio_uplink_pps`` and
    ``sim.radio_limit_handshake``.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        *,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        board: BoardPose | None = None,
        drop: float = 0.0,
        delay_s: float = 0.0,
        seed: int = 0,
        step_s: float = 0.002,
        out_dir: str | Path | None = None,
        downlink_pps: float | None = None,
        tx_queue: int | None = None,
        strokes: str | Path | None = None,
        uplink_pps: float | None = None,
        limit_handshake: bool | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.board = board or BoardPose()
        self.record = CommandRecord()
        self.drop, self.delay_s, self.step_s = drop, delay_s, step_s
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self._rng = random.Random(seed)
        self._lock = threading.RLock()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.settimeout(0.05)
        stamp_arrivals(self._sock)
        self.host, self.port = self._sock.getsockname()
        self._client: tuple[str, int] | None = None
        self._queue: list[tuple[float, int, Any]] = []
        self._seq = itertools.count()
        self._running = threading.Event()
        self._threads: list[threading.Thread] = []
        self.ground_z = float(vehicle.true_state()[2])
        self.commands = CommandHandler(self)
        self.log = LogService(self)
        self.params = ParamService(self)
        self.sup_port = SupervisorPort(self)
        self.localization = LocalizationService(self)
        self.memory = MemoryService(self)
        self.packets_in = 0
        self.packets_out = 0
        self.dropped = 0
        self.bad = 0
        self.handler_errors = 0
        self.last_error = ""
        self.power = ON
        self._was_airborne = False
        sim_cfg = vehicle.cfg.sim
        limit = sim_cfg.radio_limit_handshake if limit_handshake is None else limit_handshake
        self.limit_handshake = bool(limit)
        self.uplink = Uplink(sim_cfg.radio_uplink_pps if uplink_pps is None else uplink_pps,
                             self._deliver)  # fmt: skip
        self.downlink = Downlink(
            sim_cfg.radio_downlink_pps if downlink_pps is None else downlink_pps,
            sim_cfg.radio_tx_queue if tx_queue is None else tx_queue,
            self._transmit,
        )
        self.recorder = (
            FlightRecorder(self.out_dir, vehicle, record=self.record, strokes=strokes)
            if self.out_dir is not None
            else None
        )

    @property
    def log_dropped(self) -> int:
        """Log packets dropped because the transmit queue was full."""
        return self.downlink.log_dropped

    @property
    def uri(self) -> str:
        """The cflib URI of this server."""
        return f"udp://{self.host}:{self.port}"

    # ----- lifecycle -----
    def start(self) -> VirtualCrazyflieServer:
        """Start the receive and simulation threads; returns self."""
        self._running.set()
        self._wall0 = time.monotonic() - float(self.vehicle.t)
        self.downlink.start()
        self.uplink.start()
        if self.recorder is not None:
            self.recorder.start()
        for fn, name in ((self._rx_loop, "crtp-rx"), (self._sim_loop, "crtp-sim")):
            th = threading.Thread(target=fn, name=name, daemon=True)
            th.start()
            self._threads.append(th)
        return self

    def stop(self) -> None:
        """Stop the threads, close the socket, save the outputs (if an output folder is set)."""
        self._halt()
        if self.recorder is not None:
            self.recorder.close()  # a flight in progress ends as "interrupted"
        self.save()

    def kill(self) -> None:
        """Go silent at once, like a crashed process (nothing saved; a flight's log is kept up to
        its last flush)."""
        self._halt()
        if self.recorder is not None:
            self.recorder.kill()

    def _halt(self) -> None:
        self._running.clear()
        for th in self._threads:
            th.join(timeout=2.0)
        self._threads = []
        self.uplink.stop()
        self.downlink.stop()
        self._sock.close()

    def __enter__(self) -> VirtualCrazyflieServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        if self._running.is_set():
            self.stop()

    def save(self) -> None:
        """Write ink.png and commands.jsonl into the output folder (atomically)."""
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        with self._lock:
            self.vehicle.render_png(self.out_dir / "ink.png")
        self.record.save(self.out_dir / "commands.jsonl")

    def wait_for(self, predicate, timeout_s: float) -> bool:  # noqa: ANN001
        """Poll ``predicate()`` every 10 ms until true or ``timeout_s`` passes."""
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            if predicate():
                return True
            time.sleep(0.01)
        return bool(predicate())

    # ----- state -----
    def airborne(self) -> bool:
        """True when the vehicle is off the floor it started on (3 mm above it).

        A drone drawing with its stylus on the board counts as airborne: its motors hold it up.
        """
        if self.vehicle.status.startswith(("crashed", "landed")):
            return False
        x, y, z = (float(v) for v in self.vehicle.true_state()[0:3])
        stand = getattr(self.vehicle, "stand_z", None)  # the ground under it: board, pad, floor
        return z > (stand(x, y) if stand is not None else self.ground_z) + AIRBORNE_M

    def sim_time(self) -> float:
        """The vehicle's clock (s)."""
        return float(self.vehicle.t)

    # ----- transport -----
    def send(
        self,
        port: int,
        channel: int,
        data: bytes,
        droppable: bool = False,
        to: tuple[str, int] | None = None,
        log: bool = False,
    ) -> None:
        """Queue one packet for the client (``log``: dropped if the transmit queue is full;
        ``droppable``: may be lost to the ``drop`` fault)."""
        if droppable and self.drop > 0 and self._rng.random() < self.drop:
            self.dropped += 1
            return
        pkt = bytes([header(port, channel)]) + bytes(data)
        self.downlink.put(pkt, to or self._client, log=log)

    def _transmit(self, pkt: bytes, addr: tuple[str, int] | None) -> None:
        """The radio carries one packet (after the configured delay)."""
        if self.delay_s > 0:
            self._schedule(self.delay_s, lambda: self._wire(pkt, addr))
        else:
            self._wire(pkt, addr)

    def _sendto(self, pkt: bytes, addr: tuple[str, int] | None = None) -> None:
        """A reply outside the transmit queue (the handshake's, the radio chip's); with
        ``limit_handshake`` it queues like any other."""
        if self.limit_handshake:
            self.downlink.put(pkt, addr or self._client)
        else:
            self._wire(pkt, addr)

    def _wire(self, pkt: bytes, addr: tuple[str, int] | None = None) -> None:
        if self.power == ALL_OFF:
            return
        addr = addr or self._client
        if addr is None:
            return
        try:
            self._sock.sendto(pkt, addr)
            self.packets_out += 1
        except OSError:
            pass

    def _schedule(self, after_s: float, fn: Any) -> None:
        with self._lock:
            heapq.heappush(self._queue, (time.monotonic() + after_s, next(self._seq), fn))

    def _rx_loop(self) -> None:
        while self._running.is_set():
            try:
                pkt, arrived, addr = receive_stamped(self._sock)
            except TimeoutError:
                continue
            except OSError:
                if not self._running.is_set():
                    return
                continue
            if not pkt:
                continue
            if len(pkt) > MAX_PACKET:  # no radio carries it: never reaches a drone
                self.bad += 1
                continue
            if addr != self._client:
                with self._lock:
                    self.log.blocks.clear()  # a new client: the old one's log blocks end
                    self._client = addr
            self.packets_in += 1
            if self.limit_handshake or not is_handshake(pkt):
                self.uplink.put(pkt, arrived)
            else:
                self._guarded(pkt)  # connect handshake: at once (toc.py)

    def _deliver(self, pkt: bytes) -> None:
        """A packet the radio delivered: to the drone after the ``delay_s`` fault."""
        if self.delay_s > 0 and not (is_handshake(pkt) and not self.limit_handshake):
            self._schedule(self.delay_s, lambda p=pkt: self._guarded(p))
        else:
            self._guarded(pkt)

    def _guarded(self, pkt: bytes) -> None:
        """Handle a packet; a service failing on it is counted, the server goes on."""
        try:
            self._handle(pkt)
        except Exception as e:  # noqa: BLE001 - a bad packet must not stop the drone
            self.handler_errors += 1
            self.last_error = f"{type(e).__name__}: {e} (packet {pkt.hex()})"

    def _sim_loop(self) -> None:
        next_t = time.monotonic()
        while self._running.is_set():
            next_t += self.step_s
            left = next_t - time.monotonic()
            if left > 0:
                time.sleep(left)
            else:
                next_t = time.monotonic()
            due = []
            with self._lock:
                target = time.monotonic() - self._wall0
                dt = min(target - float(self.vehicle.t), 0.05)
                if dt > 0:
                    self.vehicle.advance(dt)
                if dt < -0.05:  # the simulator fell behind its budget: let wall time slip
                    self._wall0 = time.monotonic() - float(self.vehicle.t)
                now = time.monotonic()
                while self._queue and self._queue[0][0] <= now:
                    due.append(heapq.heappop(self._queue)[2])
                airborne = self.airborne()
                if self.recorder is not None:
                    self.recorder.step(airborne)
            for fn in due:
                try:
                    fn()
                except Exception as e:  # noqa: BLE001 - as in _guarded
                    self.handler_errors += 1
                    self.last_error = f"{type(e).__name__}: {e}"
            if self.power == ON:
                self.log.emit_due()
            if self._was_airborne and not airborne:
                self.save()  # a landing (or a crash): keep the ink as it is now
            self._was_airborne = airborne

    # ----- dispatch -----
    def _handle(self, pkt: bytes) -> None:
        if self.power == ALL_OFF:
            return
        if pkt == b"\xff":  # cflib's scan probe, answered by the radio chip, not the firmware
            self._sendto(b"\xff")
            return
        port, ch = split_header(pkt[0])
        data = pkt[1:]
        if self.power == STM_OFF and not (port == PORT_LINK and ch == 3):
            return  # the nRF still answers its bootloader commands; nothing else runs
        if port == PORT_LINK:
            self._link(ch, data)
        elif port == PORT_PLATFORM:
            self.sup_port.platform(ch, data)
        elif port == PORT_LOG:
            self.log.handle(ch, data)
        elif port == PORT_PARAM:
            self.params.handle(ch, data)
        elif port == PORT_MEM:
            self.memory.handle(ch, data)
        elif port == PORT_SUPERVISOR:
            self.sup_port.supervisor(ch, data)
        elif port == 0x6:
            self.localization.handle(ch, data)
        elif port in (PORT_GENERIC, PORT_HL) or port == 0x3:
            self.commands.handle(port, ch, data)

    def _link(self, ch: int, data: bytes) -> None:
        if ch == 0:  # echo
            self.send(PORT_LINK, 0, data)
        elif ch == 1:  # source: identify as a Crazyflie so cflib asks for the protocol version
            self.send(PORT_LINK, 1, _SOURCE)
        elif ch == 3 and len(data) >= 2 and data[0] == BOOTLOADER_MAGIC:
            self._bootloader(data[1], bytes(data[2:]))

    def _bootloader(self, cmd: int, args: bytes) -> None:
        """cflib's ``PowerSwitch``: the nRF answers and acts (:mod:`magnasketch.crtp.power`)."""
        self._wire(bytes([0xFF, BOOTLOADER_MAGIC, cmd]))  # the nRF: outside the STM's queue
        how = power_command(cmd, args)
        if how == ON:
            self.commands.note("reboot", (cmd, *args))
            self.reboot()
        elif how is not None:
            self.commands.note("power_off", (cmd, *args))
            with self._lock:
                self.power = how
                self.vehicle.setpoint_stop()  # the STM stops: motors off at once
                self.log.blocks.clear()
            self.uplink.clear()

    def power_button(self) -> None:
        """Press the power button of a drone switched off ("all off"): it boots."""
        self.reboot()

    def reboot(self) -> None:
        """The drone restarts: the vehicle reboots and its log blocks are gone."""
        with self._lock:
            self.vehicle.reboot()
            self.log.blocks.clear()
            self.localization.clear_logs()
            self.power = ON

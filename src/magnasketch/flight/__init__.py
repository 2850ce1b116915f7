"""One flight sequence, two backends: the simulator and a real Crazyflie through cflib.

- :mod:`~magnasketch.flight.sequence`: the state machine (``FlightSequence``), used by every backend
- :mod:`~magnasketch.flight.safety`: pre-flight refusals and in-flight limits
- :mod:`magnasketch.board` (outside this package, shared with sim and crtp): the board pose, the
  one place offsets are applied
- :mod:`~magnasketch.flight.crazyflie`: the cflib backend (radio://, usb://, udp://)
- :mod:`~magnasketch.flight.simbackend`: the in-process backend over the VirtualCrazyflie
- :mod:`~magnasketch.flight.run`: ``fly`` as a library call (backend from a URI, run folder)
- :mod:`~magnasketch.flight.preflight`: what is checked, set and restored on the drone
- :mod:`~magnasketch.flight.moves`: the streamed take-off, moves and lift
- :mod:`~magnasketch.flight.calibrate`: ``calibrate-board`` (carry the drone to the corners)
"""

"""Magnasketch: make a Crazyflie draw on a magnetic drawing board."""

__version__ = "0.1.0"

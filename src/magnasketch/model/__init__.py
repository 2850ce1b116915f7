"""Crazyflie + stylus dynamics, contact with the board, and linearisation."""

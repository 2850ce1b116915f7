"""What the Crazyflie does onboard: controllers, power distribution, high-level commander."""

"""One flight sequence, two backends: the simulator and a real Crazyflie through cflib."""
